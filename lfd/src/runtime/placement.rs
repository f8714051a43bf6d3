//! Where the learn's threads run. Linux mostly starts a new thread on its parent's core and
//! leaves it there until the load balancer moves one of the two, up to a scheduler tick
//! later (4 ms here): meanwhile the two share one core while the others idle.
//! [`spawn_placed`] starts threads so that parent and children work on different cores from
//! the start: the parent moves to another core if no child has started yet (a waiting child
//! most likely waits on the parent's core), and a child that finds itself on the parent's
//! core moves off it. Neither waits for the other.
//!
//! Measured on this repository's 2-core machine (2026-12-21) with a thread spawned beside a
//! busy parent, both then running a 3 ms loop: left to the scheduler, 11 of 12 children
//! started on the parent's core, and the two loops took 6.6 ms; moved apart, 3.7 ms.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};
use std::thread::Scope;

/// The parent's decision, which the first of it and its children to get there makes.
const UNDECIDED: u8 = 0;
/// A child started first: the parent stays on its core.
const PARENT_STAYS: u8 = 1;
/// No child had started: the parent moves to the core chosen before the spawn.
const PARENT_MOVES: u8 = 2;

/// `count` times `scope.spawn(work)`, placed as the module says. Where the caller may run on
/// one core only, or off Linux, plain spawns.
pub(crate) fn spawn_placed<'scope>(
    scope: &'scope Scope<'scope, '_>,
    count: usize,
    work: impl Fn() + Send + Copy + 'scope,
) {
    if count == 0 {
        return;
    }
    let cores = current_core().and_then(|here| Some((here, another_core(here)?)));
    let decision = Arc::new(AtomicU8::new(UNDECIDED));
    for _ in 0..count {
        let decision = Arc::clone(&decision);
        scope.spawn(move || {
            if let Some((here, there)) = cores {
                let parent = match decision.compare_exchange(
                    UNDECIDED,
                    PARENT_STAYS,
                    Ordering::AcqRel,
                    Ordering::Acquire,
                ) {
                    Err(PARENT_MOVES) => there,
                    _ => here,
                };
                leave_core(parent);
            }
            work();
        });
    }
    if let Some((_, there)) = cores
        && decision
            .compare_exchange(UNDECIDED, PARENT_MOVES, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
    {
        move_to_core(there);
    }
}

/// The core the calling thread runs on, where the system says.
fn current_core() -> Option<usize> {
    #[cfg(target_os = "linux")]
    return nix::sched::sched_getcpu().ok();
    #[cfg(not(target_os = "linux"))]
    None
}

/// A core other than `core` that the calling thread may run on (the next one up, wrapping).
fn another_core(core: usize) -> Option<usize> {
    #[cfg(target_os = "linux")]
    return linux::another_core(core);
    #[cfg(not(target_os = "linux"))]
    {
        let _ = core;
        None
    }
}

/// Moves the calling thread off `core` if it runs there (to any other core it may run on).
fn leave_core(core: usize) {
    #[cfg(target_os = "linux")]
    linux::leave_core(core);
    #[cfg(not(target_os = "linux"))]
    let _ = core;
}

/// Moves the calling thread to `core`.
fn move_to_core(core: usize) {
    #[cfg(target_os = "linux")]
    linux::move_to_core(core);
    #[cfg(not(target_os = "linux"))]
    let _ = core;
}

#[cfg(target_os = "linux")]
mod linux {
    //! Each move narrows the thread's affinity mask, which makes the kernel migrate it before
    //! the call returns, then restores the mask: the thread may run anywhere again, and the
    //! scheduler keeps it on its new core until it has a reason to move it.

    use nix::sched::{CpuSet, sched_getaffinity, sched_getcpu, sched_setaffinity};
    use nix::unistd::Pid;

    pub(super) fn allowed() -> Option<CpuSet> {
        sched_getaffinity(Pid::from_raw(0)).ok()
    }

    pub(super) fn cores_of(set: &CpuSet) -> impl Iterator<Item = usize> + '_ {
        (0..CpuSet::count()).filter(|&c| set.is_set(c).unwrap_or(false))
    }

    /// Runs the calling thread on `within` only, then on `allowed` again.
    fn move_within(within: &CpuSet, allowed: &CpuSet) {
        let this_thread = Pid::from_raw(0);
        if sched_setaffinity(this_thread, within).is_ok() {
            let _ = sched_setaffinity(this_thread, allowed);
        }
    }

    pub(super) fn another_core(core: usize) -> Option<usize> {
        let allowed = allowed()?;
        let mut others = cores_of(&allowed).filter(|&c| c != core).peekable();
        let lowest = *others.peek()?;
        Some(others.find(|&c| c > core).unwrap_or(lowest))
    }

    pub(super) fn leave_core(core: usize) {
        if sched_getcpu().ok() != Some(core) {
            return;
        }
        let Some(allowed) = allowed() else { return };
        let mut elsewhere = allowed;
        if elsewhere.unset(core).is_ok() && cores_of(&elsewhere).next().is_some() {
            move_within(&elsewhere, &allowed);
        }
    }

    pub(super) fn move_to_core(core: usize) {
        let Some(allowed) = allowed() else { return };
        let mut only = CpuSet::new();
        if allowed.is_set(core).unwrap_or(false) && only.set(core).is_ok() {
            move_within(&only, &allowed);
        }
    }
}

#[cfg(test)]
#[cfg(target_os = "linux")]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    fn allowed() -> nix::sched::CpuSet {
        linux::allowed().expect("affinity")
    }

    fn cores() -> usize {
        linux::cores_of(&allowed()).count()
    }

    fn busy(time: Duration) {
        let started = Instant::now();
        while started.elapsed() < time {
            std::hint::spin_loop();
        }
    }

    // The scheduler may move a thread again between a move and the look at it: most moves
    // must be seen in these tests, not all.

    #[test]
    fn moves_keep_the_threads_cores() {
        let before = allowed();
        let mut left = 0;
        let mut arrived = 0;
        for _ in 0..5 {
            let here = current_core().expect("core");
            leave_core(here);
            left += usize::from(current_core() != Some(here));
            assert_eq!(allowed(), before);
            if let Some(there) = another_core(current_core().expect("core")) {
                move_to_core(there);
                arrived += usize::from(current_core() == Some(there));
                assert_eq!(allowed(), before);
            }
        }
        if cores() > 1 {
            assert!(
                left >= 3,
                "left the core in {left} of 5 moves, {} cores",
                cores()
            );
            assert!(
                arrived >= 3,
                "arrived in {arrived} of 5 moves, {} cores",
                cores()
            );
        } else {
            assert_eq!((left, arrived), (0, 0));
            assert_eq!(another_core(current_core().expect("core")), None);
        }
    }

    #[test]
    fn parent_and_child_work_on_different_cores() {
        let mut apart = 0;
        for _ in 0..5 {
            let child = std::sync::Mutex::new(None);
            let parent = std::thread::scope(|scope| {
                let child = &child;
                spawn_placed(scope, 1, move || {
                    if let Ok(mut c) = child.lock() {
                        *c = current_core();
                    }
                    busy(Duration::from_millis(1));
                });
                // Busy, as a learn's parent is: a child left on this core would wait.
                let parent = current_core();
                busy(Duration::from_millis(1));
                parent
            });
            let child = child.into_inner().expect("lock");
            apart += usize::from(child.is_some() && child != parent);
        }
        if cores() > 1 {
            assert!(
                apart >= 3,
                "apart in {apart} of 5 spawns, {} cores",
                cores()
            );
        }
    }
}
