//! Where the learn's threads run. Linux mostly starts a new thread on its parent's core and
//! leaves it there until the load balancer moves one of the two, up to a scheduler tick
//! later (4 ms here): meanwhile the two share one core while the others idle. [`spawn_placed`]
//! starts threads that first leave their parent's core, and waits (yielding its core) until
//! they have, so that parent and children work side by side from the start.
//!
//! Measured on this repository's 2-core machine (2026-12-21) with a thread spawned beside a
//! busy parent, both then running a 3 ms loop: left to the scheduler, 11 of 12 children
//! started on the parent's core, and the two loops took 6.6 ms; moved off it, 3.7 ms.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::thread::Scope;
use std::time::{Duration, Instant};

/// How long a parent waits for its children to leave its core: a child that has not even
/// started by then is left where it is.
const PLACEMENT_WAIT: Duration = Duration::from_millis(2);

/// `count` times `scope.spawn(work)`, each child first moving off the caller's core (when it
/// may run on another). The caller then yields its core until every child has moved, or for
/// at most [`PLACEMENT_WAIT`] in all.
pub(crate) fn spawn_placed<'scope>(
    scope: &'scope Scope<'scope, '_>,
    count: usize,
    work: impl Fn() + Send + Copy + 'scope,
) {
    let parent = current_core();
    let placed = Arc::new(AtomicUsize::new(0));
    for _ in 0..count {
        let placed = Arc::clone(&placed);
        scope.spawn(move || {
            if let Some(core) = parent {
                leave_core(core);
            }
            placed.fetch_add(1, Ordering::Release);
            work();
        });
    }
    let waiting = Instant::now();
    while placed.load(Ordering::Acquire) < count && waiting.elapsed() < PLACEMENT_WAIT {
        // A child started on this core runs only when this thread lets it.
        std::thread::yield_now();
    }
}

/// The core the calling thread runs on, where the system says.
fn current_core() -> Option<usize> {
    #[cfg(target_os = "linux")]
    return nix::sched::sched_getcpu().ok();
    #[cfg(not(target_os = "linux"))]
    None
}

/// Moves the calling thread off `core` if it runs there and may run elsewhere (the kernel
/// migrates it before the call returns), then lets it run on all of its cores again; the
/// scheduler keeps it on its new core until it has a reason to move it.
fn leave_core(core: usize) {
    #[cfg(target_os = "linux")]
    linux::leave_core(core);
    #[cfg(not(target_os = "linux"))]
    let _ = core;
}

#[cfg(target_os = "linux")]
mod linux {
    use nix::sched::{CpuSet, sched_getaffinity, sched_getcpu, sched_setaffinity};
    use nix::unistd::Pid;

    pub(super) fn leave_core(core: usize) {
        let this_thread = Pid::from_raw(0);
        if sched_getcpu().ok() != Some(core) {
            return;
        }
        let Ok(allowed) = sched_getaffinity(this_thread) else {
            return;
        };
        let mut elsewhere = CpuSet::new();
        let mut any = false;
        for cpu in (0..CpuSet::count()).filter(|&c| c != core) {
            if allowed.is_set(cpu).unwrap_or(false) && elsewhere.set(cpu).is_ok() {
                any = true;
            }
        }
        // Restoring the mask does not move the thread back: its new core is in it.
        if any && sched_setaffinity(this_thread, &elsewhere).is_ok() {
            let _ = sched_setaffinity(this_thread, &allowed);
        }
    }
}

#[cfg(test)]
#[cfg(target_os = "linux")]
mod tests {
    use super::*;
    use nix::sched::{CpuSet, sched_getaffinity};
    use nix::unistd::Pid;

    fn cores() -> usize {
        let allowed = sched_getaffinity(Pid::from_raw(0)).expect("affinity");
        (0..CpuSet::count())
            .filter(|&c| allowed.is_set(c).unwrap_or(false))
            .count()
    }

    #[test]
    fn leaving_a_core_moves_off_it_and_keeps_the_threads_cores() {
        let allowed = sched_getaffinity(Pid::from_raw(0)).expect("affinity");
        // The scheduler may move the thread again between the move and the look: most
        // moves must be seen, not all.
        let mut moved = 0;
        for _ in 0..5 {
            let before = current_core().expect("core");
            leave_core(before);
            moved += usize::from(current_core() != Some(before));
            assert_eq!(
                sched_getaffinity(Pid::from_raw(0)).expect("affinity"),
                allowed
            );
        }
        if cores() > 1 {
            assert!(
                moved >= 3,
                "left the core in {moved} of 5 moves, {} cores",
                cores()
            );
        } else {
            assert_eq!(moved, 0);
        }
    }

    #[test]
    fn a_placed_child_starts_off_its_parents_core() {
        let mut apart = 0;
        for _ in 0..5 {
            let parent = current_core().expect("core");
            let child = std::sync::Mutex::new(None);
            std::thread::scope(|scope| {
                let child = &child;
                spawn_placed(scope, 1, move || {
                    if let Ok(mut c) = child.lock() {
                        *c = current_core();
                    }
                });
                // Busy, as a learn's parent is: a child left on this core would wait.
                let busy = Instant::now();
                while busy.elapsed() < Duration::from_millis(1) {
                    std::hint::spin_loop();
                }
            });
            let child = child.into_inner().expect("lock");
            apart += usize::from(child.is_some_and(|c| c != parent));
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
