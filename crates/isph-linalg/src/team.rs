//! A spinning work team for the pressure solve: many short parallel phases, each started in
//! well under a microsecond.
//!
//! One BiCGSTAB iteration with the AMG V-cycle runs about thirty parallel kernels of 10–300 µs
//! each at 25 k unknowns, with short serial work between them (the coarse levels, the scalars of
//! the iteration). Through rayon each kernel is a fork–join whose idle worker first spins and
//! then sleeps on a futex; after a serial gap of 100 µs the next 2-thread product took about
//! 50 µs longer (docs/performance.md), and at Δx = 0.01 m two threads made the solve only
//! 1.2× faster than one while the other stages gained 1.6–1.8×. A team keeps its helpers
//! spinning for the whole solve instead.
//!
//! **How it works.** [`run`] starts `rayon::current_num_threads() − 1` helpers through
//! `rayon::join` (nothing is allocated) and runs the caller's closure, the *leader*, on the
//! calling thread. The leader drives the control flow; each parallel phase
//! ([`Team::for_each`], [`Team::sum`], …) is a number of chunks, published to the helpers.
//! Each member (the leader is one) first claims its own share of the chunks, the same share
//! in every phase so that its rows stay in its core's cache, then any chunk still unclaimed.
//! The leader goes on when every chunk is done. A helper that never gets a thread (all workers
//! busy) is not waited for: the leader then does every chunk itself, so a team cannot
//! deadlock, and when the leader returns, a late helper finds the team closed and returns at
//! once.
//!
//! **Who may start a phase.** Only the leader: [`run`] hands its closure a [`Team`], a handle
//! that is neither `Sync` nor `Send`, so no chunk of a phase (a `Sync` closure, run on other
//! threads) can capture it and start a nested phase, which would reset the shared chunk count
//! while helpers still run chunks that borrow the outer phase's stack. The shared state
//! (`Crew`) has no public face, and the module is private to the crate: the solver's kernels
//! are its only users. `tests::nested_phases_do_not_compile` keeps the rule checked by the
//! compiler.
//!
//! **Determinism.** A phase's chunks are fixed by the caller from the problem alone (rows,
//! blocks), never from the threads, and each chunk writes only its own outputs; [`Team::sum`]
//! and [`Team::rows_sum`] add fixed blocks' partial sums in block order. So the results are
//! the same whichever thread runs a chunk, at any thread count.
//
// The one module of the library with `unsafe` code (the workspace denies it elsewhere): handing
// the leader's per-phase closure to threads that outlive no phase, and disjoint parts of one
// `&mut` slice to the chunks of a phase, which is what `rayon::scope` and `par_chunks_mut` do
// inside rayon. Each use states why it is sound; `Team::for_each` checks its ranges first.
//
// Written in-house: rayon has no persistent spinning team, and the OpenMP-style crates we
// know either spawn their own threads (allocating, outside the pool `isph` runs in) or block on
// futexes between regions, which is the cost this module removes.

#![allow(unsafe_code)]

use std::cell::Cell;
use std::marker::PhantomData;
use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};

use crate::reduce::{no_data, N_PARTIALS};

/// Most chunks of one phase (one claim stamp each).
pub const MAX_CHUNKS: usize = 256;

/// Most blocks of one [`Team::sum`].
pub const MAX_SUM_BLOCKS: usize = 256;

/// Blocks of a [`Team::sum`] or [`Team::rows_sum`] claimed at once (a claim is an atomic
/// compare-exchange, about 50 ns when the other thread has the line; a block of a 25 k-element
/// dot takes about 100 ns).
pub const BLOCKS_PER_CHUNK: usize = 8;

/// Fewest elements in a chunk of [`Team::rows`] (a claim costs about as much as 50 rows).
pub const MIN_ROW_CHUNK: usize = 512;

/// Chunks per thread of [`Team::rows`]: a multiple of the threads, so that equal chunks share
/// out evenly (13 chunks of 2048 rows made one of two threads do 7 at 25 k unknowns, 4 of 7 at
/// 13.5 k), and more than one, so that a thread held up by the machine is made up for.
pub const CHUNKS_PER_THREAD: usize = 4;

/// Spins of a waiting thread before it starts yielding its core (roughly 10–50 µs).
const SPINS_BEFORE_YIELD: u32 = 1 << 14;

/// The phase word: phase number (44 bits) | chunk count (20 bits).
fn pack(phase: u64, count: usize) -> u64 {
    (phase << 20) | count as u64
}

fn unpack(w: u64) -> (u64, usize) {
    (w >> 20, (w & ((1 << 20) - 1)) as usize)
}

/// The phase that last claimed a chunk, alone on its cache line (the threads claim their own
/// chunks without disturbing each other).
#[repr(align(64))]
struct Stamp(AtomicU64);

/// The work of a phase, `f(chunk)`.
type Job<'a> = &'a (dyn Fn(usize) + Sync);

/// The state a running team shares between its leader and its helpers (module documentation).
struct Crew {
    /// The current phase and its chunk count ([`pack`]).
    phase: AtomicU64,
    /// Chunk `c` is claimed in phase `p` by raising `stamps[c]` from below `p` to `p`.
    stamps: [Stamp; MAX_CHUNKS],
    done: AtomicUsize,
    /// Member numbers handed to the helpers as they start (the leader is 0).
    joined: AtomicUsize,
    /// The current phase's [`Job`]: the address of the leader's stack slot that holds it, set
    /// before the phase's chunks become claimable and valid until they are all done.
    job: AtomicPtr<()>,
    /// Set by the leader when it returns: helpers leave.
    closed: AtomicBool,
    /// A chunk panicked (its phase then panics once every chunk is done).
    poisoned: AtomicBool,
    size: usize,
}

/// The leader's handle on a running team, handed to the closure of [`run`]: every parallel
/// phase starts from it. Not `Sync` (and so `&Team` is not `Send`): a phase's chunks cannot
/// reach it, so phases never nest (module documentation).
pub struct Team<'c> {
    crew: &'c Crew,
    /// Makes the handle `!Sync` (`Cell` is `Send` but not `Sync`).
    _leader_only: PhantomData<Cell<()>>,
}

/// Runs `leader` with a team of the current rayon pool's threads and returns its result.
/// Outside a pool of several threads the leader runs alone (every phase on the calling thread).
pub fn run<R: Send>(leader: impl FnOnce(&Team<'_>) -> R + Send) -> R {
    let team = Crew {
        phase: AtomicU64::new(pack(0, 0)),
        stamps: std::array::from_fn(|_| Stamp(AtomicU64::new(0))),
        done: AtomicUsize::new(0),
        joined: AtomicUsize::new(1),
        job: AtomicPtr::new(std::ptr::null_mut()),
        closed: AtomicBool::new(false),
        poisoned: AtomicBool::new(false),
        size: rayon::current_num_threads(),
    };
    let result = with_helpers(&team, team.size - 1, leader);
    if team.poisoned.load(Ordering::Acquire) {
        panic!("a team chunk panicked");
    }
    result
}

/// `helpers` helpers started through nested `rayon::join`s around the leader.
fn with_helpers<R: Send>(
    team: &Crew,
    helpers: usize,
    leader: impl FnOnce(&Team<'_>) -> R + Send,
) -> R {
    if helpers == 0 {
        // Closed on the way out, by a panic too: `rayon::join` waits for the helpers before it
        // passes the leader's panic on.
        let _close = Close(team);
        return leader(&Team {
            crew: team,
            _leader_only: PhantomData,
        });
    }
    rayon::join(|| with_helpers(team, helpers - 1, leader), || team.help()).0
}

/// Closes the team when dropped.
struct Close<'a>(&'a Crew);

impl Drop for Close<'_> {
    fn drop(&mut self) {
        self.0.closed.store(true, Ordering::Release);
    }
}

/// Waits with `spin_loop` hints, then by yielding the core (a machine with more threads than
/// cores must let the thread being waited for run).
fn backoff(spins: &mut u32) {
    if *spins < SPINS_BEFORE_YIELD {
        *spins += 1;
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

impl Crew {
    /// A helper: runs chunks of each phase until the leader closes the team.
    fn help(&self) {
        let member = self.joined.fetch_add(1, Ordering::Relaxed);
        let mut spins = 0;
        let mut seen = 0;
        loop {
            if self.closed.load(Ordering::Acquire) {
                return;
            }
            let (phase, count) = unpack(self.phase.load(Ordering::Acquire));
            if phase == seen {
                backoff(&mut spins);
                continue;
            }
            seen = phase;
            spins = 0;
            // Loaded after the phase word, so it is this phase's job or a later one's; a chunk
            // of this phase that is still unclaimed proves the phase is not over, so it is this
            // phase's, and its slot stays valid until that chunk is counted done.
            let job = self.job.load(Ordering::Acquire);
            self.work(member, phase, count, &|c| {
                // SAFETY: see above; the leader's slot holds a `Job` until `done` reaches the
                // count, which waits for this chunk.
                let job = unsafe { *(job as *const Job<'_>) };
                if catch_unwind(AssertUnwindSafe(|| job(c))).is_err() {
                    self.poisoned.store(true, Ordering::Release);
                }
            });
        }
    }

    /// Claims and runs chunks of `phase` (`count` of them) for `member`: first its own share,
    /// `member`'s `1/size` of the chunks in order (the same rows every phase, so each thread
    /// keeps finding its rows of the matrix and the vectors in its own cache), then whatever
    /// another member has not claimed (a helper that is late or absent).
    fn work(&self, member: usize, phase: u64, count: usize, run: &dyn Fn(usize)) {
        let first = member * count / self.size;
        for k in 0..count {
            let c = (first + k) % count;
            let stamp = &self.stamps[c].0;
            let old = stamp.load(Ordering::Relaxed);
            if old < phase
                && stamp
                    .compare_exchange(old, phase, Ordering::AcqRel, Ordering::Relaxed)
                    .is_ok()
            {
                run(c);
                self.done.fetch_add(1, Ordering::AcqRel);
            }
        }
    }
}

impl Team<'_> {
    /// Threads the team may use (its helpers may not all turn up).
    pub fn size(&self) -> usize {
        self.crew.size
    }

    /// Chunks of an element-wise phase over `n` elements: [`CHUNKS_PER_THREAD`] per thread, of
    /// at least [`MIN_ROW_CHUNK`] elements. Only the work split depends on the threads: each
    /// element is computed by one chunk, alone.
    pub fn row_chunks(&self, n: usize) -> usize {
        (n / MIN_ROW_CHUNK).clamp(1, CHUNKS_PER_THREAD * self.crew.size)
    }

    /// Runs `f(c)` for every chunk `c < chunks`, on the leader and the helpers; returns when all
    /// are done. Only the leader has a [`Team`], so phases never nest.
    fn phase(&self, chunks: usize, f: &(dyn Fn(usize) + Sync)) {
        assert!(chunks <= MAX_CHUNKS, "a phase of {chunks} chunks");
        if chunks == 0 {
            return;
        }
        if self.crew.size == 1 || chunks == 1 {
            (0..chunks).for_each(f);
            return;
        }
        let crew = self.crew;
        let (phase, _) = unpack(crew.phase.load(Ordering::Relaxed));
        let phase = phase + 1;
        // The slot lives on this frame, which outlives every chunk of the phase (the wait
        // below is for all of them).
        let slot: Job<'_> = f;
        crew.job
            .store(&slot as *const Job<'_> as *mut (), Ordering::Release);
        crew.done.store(0, Ordering::Relaxed);
        crew.phase.store(pack(phase, chunks), Ordering::Release);
        // A panic must not unwind this frame while helpers may still run chunks that borrow
        // it: it is passed on once the phase is over.
        crew.work(0, phase, chunks, &|c| {
            if catch_unwind(AssertUnwindSafe(|| f(c))).is_err() {
                crew.poisoned.store(true, Ordering::Release);
            }
        });
        let mut spins = 0;
        while crew.done.load(Ordering::Acquire) < chunks {
            backoff(&mut spins);
        }
        if crew.poisoned.load(Ordering::Acquire) {
            panic!("a team chunk panicked");
        }
    }

    /// Splits `out` into the disjoint ranges `bounds(0), bounds(1), …` (`parts` of them, in
    /// increasing order) and runs `f(c, range_start, &mut out[bounds(c)])` for each as one
    /// phase.
    ///
    /// # Panics
    /// If the ranges are not increasing and disjoint or leave `out`.
    pub fn for_each<T: Send>(
        &self,
        out: &mut [T],
        parts: usize,
        bounds: impl Fn(usize) -> Range<usize> + Sync,
        f: impl Fn(usize, usize, &mut [T]) + Sync,
    ) {
        let mut none = no_data(out.len());
        self.for_each2(out, &mut none, parts, bounds, |c, lo, part, _| {
            f(c, lo, part)
        });
    }

    /// [`Team::for_each`] over two slices cut at the same ranges: `f(c, range_start, a_part,
    /// b_part)`.
    ///
    /// # Panics
    /// If the ranges are not increasing and disjoint or leave either slice.
    pub fn for_each2<T: Send, U: Send>(
        &self,
        a: &mut [T],
        b: &mut [U],
        parts: usize,
        bounds: impl Fn(usize) -> Range<usize> + Sync,
        f: impl Fn(usize, usize, &mut [T], &mut [U]) + Sync,
    ) {
        check_ranges(a.len().min(b.len()), parts, &bounds);
        let (pa, pb) = (SendPtr(a.as_mut_ptr()), SendPtr(b.as_mut_ptr()));
        self.phase(parts, &|c| {
            let r = bounds(c);
            // SAFETY: the ranges are disjoint and inside both slices (checked above), each
            // chunk is run exactly once, and both slices are borrowed mutably for the whole
            // phase.
            let (part_a, part_b) = unsafe {
                (
                    std::slice::from_raw_parts_mut(pa.get().add(r.start), r.len()),
                    std::slice::from_raw_parts_mut(pb.get().add(r.start), r.len()),
                )
            };
            f(c, r.start, part_a, part_b);
        });
    }

    /// `Σ_k f(k)` over the blocks `k < blocks ≤ MAX_SUM_BLOCKS`, the partial sums added in
    /// block order (the same bits whichever thread ran a block). One phase, each chunk a run of
    /// [`BLOCKS_PER_CHUNK`] blocks.
    pub fn sum(&self, blocks: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
        assert!(blocks <= MAX_SUM_BLOCKS, "a sum of {blocks} blocks");
        let partial: [AtomicU64; MAX_SUM_BLOCKS] = std::array::from_fn(|_| AtomicU64::new(0));
        let partial = &partial[..blocks];
        self.phase(blocks.div_ceil(BLOCKS_PER_CHUNK), &|c| {
            for k in even(blocks, blocks.div_ceil(BLOCKS_PER_CHUNK), c) {
                partial[k].store(f(k).to_bits(), Ordering::Relaxed);
            }
        });
        partial
            .iter()
            .map(|p| f64::from_bits(p.load(Ordering::Relaxed)))
            .sum()
    }

    /// `(a, b) = Σ_k a_k b_k` in the blocks of [`crate::reduce::dot`] (the same bits).
    pub fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len(), "Team::dot: lengths differ");
        let n = a.len();
        self.sum(N_PARTIALS, |k| {
            let r = even(n, N_PARTIALS, k);
            a[r.clone()].iter().zip(&b[r]).map(|(x, y)| x * y).sum()
        })
    }

    /// `‖a‖₂` through [`Team::dot`].
    pub fn norm(&self, a: &[f64]) -> f64 {
        self.dot(a, a).sqrt()
    }

    /// `f(i, &mut out[i])` for every `i`, in one phase of [`Team::row_chunks`] equal chunks.
    pub fn rows<T: Send>(&self, out: &mut [T], f: impl Fn(usize, &mut T) + Sync) {
        let mut none = no_data(out.len());
        self.rows2(out, &mut none, |i, o, _| f(i, o));
    }

    /// `f(i, &mut out[i])` for every `i`, in one phase, and the sums of the `K` values each call
    /// returns, over the blocks of [`Team::dot`] and added in block order: the same bits as
    /// separate dot products of the values, without reading the vectors again.
    pub fn rows_sum<T: Send, const K: usize>(
        &self,
        out: &mut [T],
        f: impl Fn(usize, &mut T) -> [f64; K] + Sync,
    ) -> [f64; K] {
        let mut none = no_data(out.len());
        self.rows2_sum(out, &mut none, |i, o, _| f(i, o))
    }

    /// [`Team::rows_sum`] over two slices of the same length: `f(i, &mut a[i], &mut b[i])`.
    pub fn rows2_sum<T: Send, U: Send, const K: usize>(
        &self,
        a: &mut [T],
        b: &mut [U],
        f: impl Fn(usize, &mut T, &mut U) -> [f64; K] + Sync,
    ) -> [f64; K] {
        assert_eq!(a.len(), b.len(), "Team::rows2_sum: lengths differ");
        let n = a.len();
        let chunks = N_PARTIALS.div_ceil(BLOCKS_PER_CHUNK);
        let partial: [[AtomicU64; K]; N_PARTIALS] =
            std::array::from_fn(|_| std::array::from_fn(|_| AtomicU64::new(0)));
        // Chunk c: the rows of its blocks (whole blocks, so each block's sum is one run).
        let blocks = |c: usize| even(N_PARTIALS, chunks, c);
        let rows = |c: usize| {
            let b = blocks(c);
            even(n, N_PARTIALS, b.start).start..even(n, N_PARTIALS, b.end - 1).end
        };
        self.for_each2(a, b, chunks, rows, |c, lo, part_a, part_b| {
            for k in blocks(c) {
                let r = even(n, N_PARTIALS, k);
                let local = r.start - lo..r.end - lo;
                let mut sum = [-0.0; K];
                for ((i, x), y) in r.zip(&mut part_a[local.clone()]).zip(&mut part_b[local]) {
                    for (s, v) in sum.iter_mut().zip(f(i, x, y)) {
                        *s += v;
                    }
                }
                for (p, s) in partial[k].iter().zip(sum) {
                    p.store(s.to_bits(), Ordering::Relaxed);
                }
            }
        });
        std::array::from_fn(|q| {
            partial
                .iter()
                .map(|p| f64::from_bits(p[q].load(Ordering::Relaxed)))
                .sum()
        })
    }

    /// `f(i, &mut a[i], &mut b[i])` for every `i`, in one phase of [`Team::row_chunks`] chunks.
    pub fn rows2<T: Send, U: Send>(
        &self,
        a: &mut [T],
        b: &mut [U],
        f: impl Fn(usize, &mut T, &mut U) + Sync,
    ) {
        assert_eq!(a.len(), b.len(), "Team::rows2: lengths differ");
        let n = a.len();
        let parts = self.row_chunks(n);
        self.for_each2(
            a,
            b,
            parts,
            |c| even(n, parts, c),
            |_, lo, pa, pb| {
                for (k, (x, y)) in pa.iter_mut().zip(pb.iter_mut()).enumerate() {
                    f(lo + k, x, y);
                }
            },
        );
    }
}

/// Panics unless `bounds(0..parts)` are increasing, disjoint ranges inside `0..len`.
fn check_ranges(len: usize, parts: usize, bounds: &impl Fn(usize) -> Range<usize>) {
    let mut end = 0;
    for c in 0..parts {
        let r = bounds(c);
        assert!(
            r.start >= end && r.start <= r.end && r.end <= len,
            "team chunk {c}: range {r:?} overlaps or leaves 0..{len}"
        );
        end = r.end;
    }
}

/// `0..n` cut into `parts` ranges of equal length (the last shorter): the `c`-th.
pub fn even(n: usize, parts: usize, c: usize) -> Range<usize> {
    let len = n.div_ceil(parts.max(1)).max(1);
    (c * len).min(n)..((c + 1) * len).min(n)
}

/// A raw pointer that may cross threads (the phases above keep its uses disjoint).
struct SendPtr<T>(*mut T);

impl<T> Clone for SendPtr<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for SendPtr<T> {}

impl<T> SendPtr<T> {
    fn get(self) -> *mut T {
        self.0
    }
}

// SAFETY: used only to hand disjoint sub-slices of one `&mut [T]` (T: Send) to the chunks.
unsafe impl<T: Send> Send for SendPtr<T> {}
unsafe impl<T: Send> Sync for SendPtr<T> {}

/// `nested_phases_do_not_compile`: if [`Team`] were `Sync`, `_` below would have two
/// candidates (`()` and `LeaderIsSync`) and the crate would not compile. A phase's closure must
/// be `Sync`, which a closure holding `&Team` is only when `Team` is; so no chunk can start a
/// phase (the check that Miri cannot run here: this toolchain has no Miri).
const _: () = {
    trait AmbiguousIfSync<Marker> {
        fn check() {}
    }
    impl<T: ?Sized> AmbiguousIfSync<()> for T {}
    struct LeaderIsSync;
    impl<T: ?Sized + Sync> AmbiguousIfSync<LeaderIsSync> for T {}
    let _ = <Team<'static> as AmbiguousIfSync<_>>::check;
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::in_pool;

    #[test]
    fn phases_cover_every_chunk_once_at_any_thread_count() {
        for threads in [1, 2, 3] {
            in_pool(threads, || {
                run(|team| {
                    let mut v = vec![0usize; 10_000];
                    for round in 1..=50 {
                        team.for_each(
                            &mut v,
                            37,
                            |c| even(10_000, 37, c),
                            |_, lo, part| {
                                for (k, x) in part.iter_mut().enumerate() {
                                    *x += lo + k + round;
                                }
                            },
                        );
                    }
                    let expected: Vec<usize> = (0..10_000).map(|i| 50 * i + 1275).collect();
                    assert_eq!(v, expected, "{threads} threads");
                });
            });
        }
    }

    #[test]
    fn sums_are_bit_identical_at_any_thread_count() {
        let x: Vec<f64> = (0..50_000)
            .map(|i| ((i * 7919) % 1013) as f64 * 1e-3 - 0.4)
            .collect();
        let total = |threads| {
            in_pool(threads, || {
                run(|team| {
                    let ours = team.dot(&x, &x);
                    assert_eq!(ours.to_bits(), crate::reduce::dot(&x, &x).to_bits());
                    ours.to_bits()
                })
            })
        };
        let one = total(1);
        assert_eq!(one, total(2));
        assert_eq!(one, total(4));
    }

    #[test]
    fn fused_sums_equal_separate_dots_bit_for_bit() {
        for n in [5, 1000, 30_011] {
            let x: Vec<f64> = (0..n)
                .map(|i| ((i * 7919) % 1013) as f64 * 1e-3 - 0.4)
                .collect();
            for threads in [1, 2, 3] {
                in_pool(threads, || {
                    run(|team| {
                        let mut y = vec![0.0; n];
                        let mut z = vec![0.0; n];
                        let [xy, yy] = team.rows_sum(&mut y, |i, y| {
                            *y = 3.0 * x[i] - 0.1;
                            [x[i] * *y, *y * *y]
                        });
                        assert_eq!(xy.to_bits(), crate::reduce::dot(&x, &y).to_bits());
                        assert_eq!(yy.to_bits(), crate::reduce::dot(&y, &y).to_bits());
                        let [zz] = team.rows2_sum(&mut y, &mut z, |i, y, z| {
                            *y += 1.0;
                            *z = x[i] * *y;
                            [*z * *z]
                        });
                        assert_eq!(zz.to_bits(), crate::reduce::dot(&z, &z).to_bits());
                        assert!(y.iter().zip(&x).all(|(y, x)| *y == 3.0 * x - 0.1 + 1.0));
                    });
                });
            }
        }
    }

    #[test]
    fn a_team_without_free_helpers_still_finishes() {
        // Both workers of a 2-thread pool run a team at once: each leader finds its helper's
        // job not taken and must do its phases alone.
        in_pool(2, || {
            rayon::join(
                || run(|team| team.sum(8, |c| c as f64)),
                || run(|team| team.sum(8, |c| 2.0 * c as f64)),
            )
        });
    }

    #[test]
    #[should_panic(expected = "a team chunk panicked")]
    fn a_panicking_chunk_is_passed_on_after_its_phase() {
        in_pool(2, || {
            run(|team| {
                let mut v = vec![0u8; 8 * MIN_ROW_CHUNK];
                team.rows(&mut v, |i, _| assert!(i != 3 * MIN_ROW_CHUNK, "row {i}"));
            })
        });
    }

    #[test]
    fn a_chunk_may_run_a_team_of_its_own() {
        // The inner team is a separate crew (its own phase counter): it cannot disturb the
        // outer phase, and its helpers find no free thread, so its leader works alone.
        in_pool(2, || {
            run(|team| {
                let mut v = vec![0.0f64; 4 * MIN_ROW_CHUNK];
                team.rows(&mut v, |i, x| {
                    *x = run(|inner| inner.sum(4, |c| (i + c) as f64))
                });
                assert!(v.iter().enumerate().all(|(i, x)| *x == (4 * i + 6) as f64));
            })
        });
    }

    #[test]
    #[should_panic(expected = "overlaps")]
    fn overlapping_ranges_are_refused() {
        run(|team| {
            let mut v = vec![0; 10];
            team.for_each(&mut v, 2, |c| c * 3..c * 3 + 5, |_, _, _| {});
        });
    }
}
