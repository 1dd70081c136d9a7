//! Keeping the thread pool awake through a time loop.
//!
//! A step of the time loop has about seven short parallel regions (per-particle passes and the
//! two phases of each pair sweep). Between them rayon's idle workers go to sleep after a few
//! dozen yields, and waking them costs 20–30 µs each on a virtual machine: on the 9,000-particle
//! demo that was about 15 % of a step, five context switches per step. [`awake`] runs a loop
//! with the other workers held in a busy loop that takes the pool's pending work
//! (`rayon::yield_now`) instead of sleeping — OpenMP's "active" wait policy — and yields the
//! core to the operating system when nothing is pending, so that other programs sharing the
//! cores still run. It changes no result (which thread runs which task never matters: the pair
//! loops' bands and the reductions are fixed).

use std::sync::atomic::{AtomicBool, Ordering};

/// Runs `f` on the current thread of the current rayon pool while the pool's other workers
/// wait busily for its parallel work; returns what `f` returns. On a pool of one thread, or
/// outside a pool, it is `f()`.
pub fn awake<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let n = rayon::current_num_threads();
    let Some(me) = rayon::current_thread_index() else {
        return f();
    };
    if n <= 1 {
        return f();
    }
    let done = AtomicBool::new(false);
    rayon::in_place_scope(|s| {
        for _ in 1..n {
            let done = &done;
            s.spawn(move |_| {
                // A helper picked up by the thread running `f` (while `f` waits inside a
                // parallel region) must not hold it: it returns at once.
                if rayon::current_thread_index() == Some(me) {
                    return;
                }
                while !done.load(Ordering::Acquire) {
                    // Nothing pending: give the core to any other runnable thread (a second
                    // simulation, the test harness) instead of spinning on it.
                    if rayon::yield_now() != Some(rayon::Yield::Executed) {
                        std::thread::yield_now();
                    }
                }
            });
        }
        // Set on return and on unwinding alike: a panic in `f` must release the helpers, or
        // the scope would wait for them forever.
        let _release = Release(&done);
        f()
    })
}

/// Runs `f` on a worker of the current rayon pool (the global one outside any) and waits for
/// it, the other workers held awake ([`awake`]): the parallel loops inside then start from a
/// worker (work stealing) instead of handing every loop over from this thread and waiting for
/// it (two wake-ups per loop, eight loops per step).
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let mut out = None;
    rayon::scope(|s| s.spawn(|_| out = Some(awake(f))));
    out.expect("the pool ran the job")
}

struct Release<'a>(&'a AtomicBool);

impl Drop for Release<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// Parallel work inside `awake` gives the results it gives outside, and `awake` returns.
    #[test]
    fn parallel_work_inside_awake_completes() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let sum = pool.install(|| {
            awake(|| {
                (0..200)
                    .map(|k| (0..10_000u64).into_par_iter().map(|i| i * k).sum::<u64>())
                    .sum::<u64>()
            })
        });
        let expect: u64 = (0..200u64).map(|k| k * (10_000 * 9_999 / 2)).sum();
        assert_eq!(sum, expect);
        // Outside a pool it just runs.
        assert_eq!(awake(|| 7), 7);
    }

    /// A panic inside `awake` reaches the caller instead of leaving the helpers spinning.
    #[test]
    fn a_panic_inside_awake_propagates() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = pool.install(|| {
            std::panic::catch_unwind(|| {
                awake(|| {
                    let s: u64 = (0..1000u64).into_par_iter().sum();
                    if s > 0 {
                        panic!("deliberate");
                    }
                    s
                })
            })
        });
        assert!(r.is_err());
    }
}
