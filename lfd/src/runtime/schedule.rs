//! Running the learn's work on all cores. [`parallel_map`] runs independent items;
//! [`stroke_pipeline`] runs the per-stroke chain (align the stroke, fit a mixture to each of
//! its coordinates, then finish it: GMR and DMP) with every step starting as soon as the
//! steps it needs are done. Run as three phases instead, the whole learn waited at each
//! phase's end for its slowest task while the other cores idled, and paid a thread start
//! per phase. Results never depend on the number of threads or on the order steps ran in.
//! Workers start off their parent's core (`placement`).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, OnceLock};

use crate::error::LearnError;
use crate::runtime::placement::spawn_placed;

/// `f` of every item on up to `threads` threads (scoped, taking items in order from a
/// shared counter), results in the items' order; `None` where a worker stopped before
/// storing its result.
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<Option<R>> {
    let results: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let work = || {
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(item) = items.get(i) else { break };
            let result = f(item);
            if let Ok(mut slot) = results[i].lock() {
                *slot = Some(result);
            }
        }
    };
    std::thread::scope(|scope| {
        spawn_placed(scope, threads.min(items.len()).max(1) - 1, work);
        work();
    });
    results
        .into_iter()
        .map(|slot| slot.into_inner().ok().flatten())
        .collect()
}

/// The three steps of a stroke, and what orders the fits among themselves.
pub(crate) struct StrokeSteps<Align, Fit, Finish, Size> {
    /// Aligns stroke `k`.
    pub align: Align,
    /// Fits coordinate `d` of aligned stroke `k`.
    pub fit: Fit,
    /// Finishes stroke `k` from its alignment and its coordinates' fits, in order.
    pub finish: Finish,
    /// The work of a fit of aligned stroke `k` (larger fits start first, so that the last
    /// step to start is a small one).
    pub size: Size,
}

/// A step ready to run.
#[derive(Debug, Clone, Copy)]
enum Step {
    Align(usize),
    Fit(usize, usize),
    Finish(usize),
}

/// Which steps are ready, and how many are not yet done.
struct Board {
    aligns: Vec<usize>,
    /// Ready fits as `(size, stroke, coordinate)`, taken largest first.
    fits: Vec<(usize, usize, usize)>,
    finishes: Vec<usize>,
    /// Fits still to finish, per stroke.
    fits_left: Vec<usize>,
    /// Steps not yet done (ready, running, or waiting for others).
    outstanding: usize,
    stop: bool,
}

impl Board {
    fn take(&mut self) -> Option<Step> {
        if let Some(k) = self.aligns.pop() {
            return Some(Step::Align(k));
        }
        let largest = (0..self.fits.len()).max_by_key(|&i| {
            let (size, k, d) = self.fits[i];
            // Equal sizes go in (stroke, coordinate) order.
            (size, std::cmp::Reverse((k, d)))
        });
        if let Some(i) = largest {
            let (_, k, d) = self.fits.swap_remove(i);
            return Some(Step::Fit(k, d));
        }
        self.finishes.pop().map(Step::Finish)
    }
}

/// Runs `steps` for `strokes` strokes of `dims` coordinates on up to `threads` threads and
/// returns each stroke's finished result, in stroke order. A step that fails takes the steps
/// that need it with it; the error returned is that of the first failed step in (stroke,
/// step, coordinate) order, whatever order the steps ran in. `stopped()` is asked before
/// each step; once it says yes no further step starts, and the result is
/// `LearnError::Cancelled`.
pub(crate) fn stroke_pipeline<A, F, R>(
    strokes: usize,
    dims: usize,
    threads: usize,
    steps: StrokeSteps<
        impl Fn(usize) -> Result<A, LearnError> + Sync,
        impl Fn(&A, usize, usize) -> Result<F, LearnError> + Sync,
        impl Fn(&A, &[&F], usize) -> Result<R, LearnError> + Sync,
        impl Fn(&A, usize) -> usize + Sync,
    >,
    stopped: impl Fn() -> bool + Sync,
) -> Result<Vec<R>, LearnError>
where
    A: Send + Sync,
    F: Send + Sync,
    R: Send + Sync,
{
    let aligned: Vec<OnceLock<Result<A, LearnError>>> =
        (0..strokes).map(|_| OnceLock::new()).collect();
    let fitted: Vec<OnceLock<Result<F, LearnError>>> =
        (0..strokes * dims).map(|_| OnceLock::new()).collect();
    let finished: Vec<OnceLock<Result<R, LearnError>>> =
        (0..strokes).map(|_| OnceLock::new()).collect();
    let board = Mutex::new(Board {
        // Popped from the back: stroke 0 first.
        aligns: (0..strokes).rev().collect(),
        fits: Vec::new(),
        finishes: Vec::new(),
        fits_left: vec![dims; strokes],
        outstanding: strokes * (dims + 2),
        stop: false,
    });
    let changed = Condvar::new();
    let cancelled = AtomicBool::new(false);

    // Runs one step, stores its result and says what it settles: the steps it made ready,
    // and how many steps that needed it will now never run (they count as done).
    let run = |step: Step| -> (Vec<Step>, usize) {
        match step {
            Step::Align(k) => {
                let result = (steps.align)(k);
                let ok = result.is_ok();
                let _ = aligned[k].set(result);
                if ok && dims == 0 {
                    (vec![Step::Finish(k)], 0)
                } else if ok {
                    ((0..dims).map(|d| Step::Fit(k, d)).collect(), 0)
                } else {
                    (Vec::new(), dims + 1)
                }
            }
            Step::Fit(k, d) => {
                let result = match aligned[k].get() {
                    Some(Ok(a)) => (steps.fit)(a, k, d),
                    _ => Err(stopped_step(k, d)),
                };
                let _ = fitted[k * dims + d].set(result);
                (vec![Step::Finish(k)], 0)
            }
            Step::Finish(k) => {
                let fits: Option<Vec<&F>> = (0..dims)
                    .map(|d| fitted[k * dims + d].get().and_then(|r| r.as_ref().ok()))
                    .collect();
                // A stroke whose fit failed is not finished; the failure is reported.
                if let (Some(Ok(a)), Some(fits)) = (aligned[k].get(), fits) {
                    let _ = finished[k].set((steps.finish)(a, &fits, k));
                }
                (Vec::new(), 0)
            }
        }
    };
    let settle = |board: &mut Board, (unblocked, skipped): (Vec<Step>, usize)| {
        board.outstanding = board.outstanding.saturating_sub(1 + skipped);
        for next in unblocked {
            match next {
                Step::Fit(k, d) => {
                    let size = match aligned[k].get() {
                        Some(Ok(a)) => (steps.size)(a, k),
                        _ => 0,
                    };
                    board.fits.push((size, k, d));
                }
                // A finish is ready once the last of its stroke's fits is done.
                Step::Finish(k) => {
                    board.fits_left[k] = board.fits_left[k].saturating_sub(1);
                    if board.fits_left[k] == 0 {
                        board.finishes.push(k);
                    }
                }
                Step::Align(k) => board.aligns.push(k),
            }
        }
    };
    let work = || {
        let mut done = None;
        loop {
            let step = {
                let Ok(mut guard) = board.lock() else { return };
                if let Some(report) = done.take() {
                    settle(&mut guard, report);
                    changed.notify_all();
                }
                loop {
                    if guard.stop || guard.outstanding == 0 {
                        return;
                    }
                    if let Some(step) = guard.take() {
                        break step;
                    }
                    guard = match changed.wait(guard) {
                        Ok(g) => g,
                        Err(_) => return,
                    };
                }
            };
            if stopped() {
                cancelled.store(true, Ordering::Relaxed);
                if let Ok(mut guard) = board.lock() {
                    guard.stop = true;
                }
                changed.notify_all();
                return;
            }
            let unwinding = StopOnUnwind {
                board: &board,
                changed: &changed,
            };
            done = Some(run(step));
            std::mem::forget(unwinding);
        }
    };
    std::thread::scope(|scope| {
        spawn_placed(scope, threads.min(strokes * dims).max(1) - 1, work);
        work();
    });
    if cancelled.load(Ordering::Relaxed) {
        return Err(LearnError::Cancelled);
    }
    let mut fitted = fitted.into_iter().map(OnceLock::into_inner);
    let mut results = Vec::with_capacity(strokes);
    for (k, (alignment, result)) in aligned.into_iter().zip(finished).enumerate() {
        alignment
            .into_inner()
            .unwrap_or_else(|| Err(stopped_step(k, 0)))?;
        for d in 0..dims {
            fitted
                .next()
                .flatten()
                .unwrap_or_else(|| Err(stopped_step(k, d)))?;
        }
        results.push(
            result
                .into_inner()
                .unwrap_or_else(|| Err(stopped_step(k, 0)))?,
        );
    }
    Ok(results)
}

/// Stops the pipeline if a step panics: the other workers would otherwise wait for its
/// result forever instead of returning, and the panic reach the caller when the threads are
/// joined.
struct StopOnUnwind<'a> {
    board: &'a Mutex<Board>,
    changed: &'a Condvar,
}

impl Drop for StopOnUnwind<'_> {
    fn drop(&mut self) {
        let mut board = self
            .board
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        board.stop = true;
        self.changed.notify_all();
    }
}

/// The error for a step whose worker stopped before storing its result.
pub(crate) fn stopped_step(stroke: usize, dim: usize) -> LearnError {
    LearnError::Mixture {
        stroke,
        dim,
        reason: "a worker thread stopped unexpectedly".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;

    fn failure(stroke: usize, dim: usize) -> LearnError {
        LearnError::Mixture {
            stroke,
            dim,
            reason: "test failure".into(),
        }
    }

    /// Each stroke's alignment and fits, or the error.
    type Outcome = Result<Vec<(usize, Vec<u64>)>, LearnError>;

    /// A pipeline over `strokes × dims` whose steps record that they ran after what they
    /// need; `fail` makes those fits fail.
    fn run_pipeline(
        strokes: usize,
        dims: usize,
        threads: usize,
        fail: &[(usize, usize)],
        stop_after: Option<usize>,
    ) -> (Outcome, Vec<usize>) {
        let runs: Vec<AtomicUsize> = (0..strokes * (dims + 2))
            .map(|_| AtomicUsize::new(0))
            .collect();
        let out_of_order = AtomicBool::new(false);
        let started = AtomicUsize::new(0);
        let steps = StrokeSteps {
            align: |k: usize| {
                runs[k].fetch_add(1, Ordering::SeqCst);
                Ok(k * 10)
            },
            fit: |a: &usize, k: usize, d: usize| {
                if *a != k * 10 || runs[k].load(Ordering::SeqCst) != 1 {
                    out_of_order.store(true, Ordering::SeqCst);
                }
                runs[strokes + k * dims + d].fetch_add(1, Ordering::SeqCst);
                // Uneven work, so that the threads interleave differently from run to run.
                let mut x = (k * 7 + d) as u64 + 1;
                for _ in 0..(1000 * ((k + d) % 3 + 1)) {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                }
                if fail.contains(&(k, d)) {
                    Err(failure(k, d))
                } else {
                    Ok(x)
                }
            },
            finish: |a: &usize, fits: &[&u64], k: usize| {
                let fitted =
                    (0..dims).all(|d| runs[strokes + k * dims + d].load(Ordering::SeqCst) == 1);
                if !fitted || fits.len() != dims {
                    out_of_order.store(true, Ordering::SeqCst);
                }
                runs[strokes * (dims + 1) + k].fetch_add(1, Ordering::SeqCst);
                Ok((*a, fits.iter().map(|&&x| x).collect()))
            },
            size: |_: &usize, k: usize| k % 3,
        };
        let stopped = || stop_after.is_some_and(|n| started.fetch_add(1, Ordering::SeqCst) >= n);
        let result = stroke_pipeline(strokes, dims, threads, steps, stopped);
        assert!(
            !out_of_order.load(Ordering::SeqCst),
            "a step ran before what it needs"
        );
        (
            result,
            runs.iter().map(|r| r.load(Ordering::SeqCst)).collect(),
        )
    }

    #[test]
    fn every_step_runs_once_after_what_it_needs_and_threads_do_not_change_results() {
        let (one, runs) = run_pipeline(5, 2, 1, &[], None);
        assert!(runs.iter().all(|&r| r == 1), "{runs:?}");
        let one = one.expect("runs");
        assert_eq!(one.len(), 5);
        assert!(
            one.iter()
                .enumerate()
                .all(|(k, (a, fits))| *a == k * 10 && fits.len() == 2)
        );
        for threads in [2, 3, 8] {
            for _ in 0..20 {
                let (many, runs) = run_pipeline(5, 2, threads, &[], None);
                assert!(runs.iter().all(|&r| r == 1), "{runs:?}");
                assert_eq!(many.expect("runs"), one);
            }
        }
        // One stroke, one coordinate: a chain with nothing to share.
        let (single, _) = run_pipeline(1, 1, 4, &[], None);
        assert_eq!(single.expect("runs").len(), 1);
        // No coordinates: each stroke is finished straight after its alignment.
        let (bare, runs) = run_pipeline(3, 0, 2, &[], None);
        assert_eq!(bare.expect("runs").len(), 3);
        assert!(runs.iter().all(|&r| r == 1), "{runs:?}");
    }

    #[test]
    fn the_first_failure_in_stroke_order_is_reported_whatever_ran_first() {
        for threads in [1, 2, 4] {
            for _ in 0..10 {
                let (result, runs) = run_pipeline(5, 2, threads, &[(3, 1), (1, 0), (1, 1)], None);
                assert_eq!(result, Err(failure(1, 0)), "threads {threads}");
                // The failed strokes are not finished; the others are.
                let finishes = &runs[5 * 3..];
                assert_eq!(finishes, &[1, 0, 1, 0, 1], "threads {threads}");
            }
        }
    }

    #[test]
    fn a_panicking_step_reaches_the_caller_instead_of_hanging_the_others() {
        for threads in [1, 2, 4] {
            let caught = std::panic::catch_unwind(|| {
                stroke_pipeline(
                    4,
                    2,
                    threads,
                    StrokeSteps {
                        align: |k: usize| Ok(k),
                        fit: |_: &usize, k: usize, d: usize| {
                            assert!((k, d) != (2, 1), "a step that panics");
                            Ok(())
                        },
                        finish: |_: &usize, _: &[&()], _: usize| Ok(()),
                        size: |_: &usize, _: usize| 0,
                    },
                    || false,
                )
            });
            assert!(caught.is_err(), "threads {threads}");
        }
    }

    #[test]
    fn a_stop_request_starts_no_further_step() {
        for threads in [1, 2] {
            let (result, runs) = run_pipeline(5, 2, threads, &[], Some(3));
            assert_eq!(result, Err(LearnError::Cancelled));
            assert!(runs.iter().sum::<usize>() <= 3 + threads, "{runs:?}");
        }
    }
}
