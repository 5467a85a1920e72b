//! The threads the core is handed: [`Workers`], the caller's own thread or a rayon pool
//! the caller built.
//!
//! The core never starts a thread (crate doc). Where its work splits into independent
//! jobs (the show check's frames, the assignment's dual lower bound), it runs them
//! through the `Workers` its caller passes and combines the results in job order, so a
//! result is the same bits whichever variant runs it and however many threads the
//! pool has. The runtime, the tools and the CLI build the pool (one thread per core)
//! and hand it down; tests use [`Workers::Here`] or a small pool.

use rayon::prelude::*;

/// Where the core runs independent jobs. Neither variant starts a thread: `Here` uses
/// the calling thread, `Pool` the threads of a pool that already exists.
#[derive(Debug, Clone, Copy)]
pub enum Workers<'a> {
    /// Every job on the calling thread, one after the other, in job order.
    Here,
    /// Jobs on the threads of the caller's pool, while the calling thread waits
    /// (or, when it is one of the pool's threads, takes part).
    Pool(&'a rayon::ThreadPool),
}

impl<'a> From<&'a rayon::ThreadPool> for Workers<'a> {
    fn from(pool: &'a rayon::ThreadPool) -> Self {
        Workers::Pool(pool)
    }
}

impl Workers<'_> {
    /// How many jobs can run at once: 1 here, the pool's number of threads.
    pub fn threads(&self) -> usize {
        match self {
            Workers::Here => 1,
            Workers::Pool(pool) => pool.current_num_threads().max(1),
        }
    }

    /// Runs `job(0), …, job(jobs − 1)` and returns their results in job order, whatever
    /// order they ran in.
    pub fn map<T, F>(&self, jobs: usize, job: F) -> Vec<T>
    where
        T: Send,
        F: Fn(usize) -> T + Sync + Send,
    {
        match self {
            Workers::Here => (0..jobs).map(job).collect(),
            Workers::Pool(pool) => pool.install(|| (0..jobs).into_par_iter().map(job).collect()),
        }
    }

    /// Runs `job(k, &mut states[k])` for every k: one job per state, each with its own
    /// state, so a job can keep buffers (and accumulate results) from one call to the
    /// next.
    pub fn each_mut<S, F>(&self, states: &mut [S], job: F)
    where
        S: Send,
        F: Fn(usize, &mut S) + Sync + Send,
    {
        match self {
            Workers::Here => {
                for (k, s) in states.iter_mut().enumerate() {
                    job(k, s);
                }
            }
            Workers::Pool(pool) => pool.install(|| {
                states
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(k, s)| job(k, s))
            }),
        }
    }
}

/// A pool of `threads` threads for the tests of the modules that take [`Workers`],
/// built once per thread count and shared by the tests of one test binary.
#[cfg(test)]
pub(crate) fn test_pool(threads: usize) -> &'static rayon::ThreadPool {
    use std::sync::{Mutex, OnceLock};
    static POOLS: OnceLock<Mutex<Vec<(usize, &'static rayon::ThreadPool)>>> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(|| Mutex::new(Vec::new()))
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return pool;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("test pool");
    let pool: &'static rayon::ThreadPool = Box::leak(Box::new(pool));
    pools.push((threads, pool));
    pool
}

#[cfg(test)]
mod tests {
    //! Contract: `map` returns the results in job order and `each_mut` hands job k its
    //! own state k, here and on pools of several sizes.
    use super::*;

    #[test]
    fn results_come_back_in_job_order() {
        for workers in [
            Workers::Here,
            Workers::Pool(test_pool(2)),
            Workers::Pool(test_pool(3)),
        ] {
            let squares = workers.map(50, |k| k * k);
            assert_eq!(squares, (0..50).map(|k| k * k).collect::<Vec<_>>());
            let mut states = vec![0usize; 7];
            workers.each_mut(&mut states, |k, s| *s += 10 * k + 1);
            workers.each_mut(&mut states, |k, s| *s += 10 * k + 1);
            assert_eq!(states, (0..7).map(|k| 20 * k + 2).collect::<Vec<_>>());
        }
        assert_eq!(Workers::Here.threads(), 1);
        assert_eq!(Workers::Pool(test_pool(3)).threads(), 3);
    }
}
