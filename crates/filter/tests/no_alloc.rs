//! No allocation per step after the first: a counting global allocator watches a run of steps.

mod common;

use common::{filter, world};
use mcl_filter::{FilterConfig, Initialization, ResamplePolicy};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted (const-initialised: reading it does not
    /// allocate).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn note_allocation() {
    if COUNTED.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_do_not_allocate() {
    let steps = 40;
    let w = world(31, 10, steps, None);
    let mut config = FilterConfig::new(5 * mcl_filter::PARTICLE_CHUNK, 3);
    config.policy = ResamplePolicy::always();
    let mut f = filter(config, common::prior());
    // Run inside the pool: jobs spawned from a worker go to its local deque, which stops growing
    // once warm; jobs injected from outside the pool go through a block-allocating queue.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    // Worker threads start asynchronously, and a thread's start allocates (its name, its
    // thread-local state): on a loaded machine a worker may first run inside the counted steps.
    // Wait until every worker has run something.
    pool.broadcast(|_| ());
    // Count only the threads that run the filter: this one and the pool's workers. The test
    // harness's main thread allocates (its table of running tests) right after it spawns this
    // thread, which on a loaded machine can fall inside the counted steps (seen: 1 run in 60
    // with both cores busy, the allocation traced to libtest's `run_tests`).
    COUNTED.with(|c| c.set(true));
    pool.broadcast(|_| COUNTED.with(|c| c.set(true)));
    let during = pool.install(|| {
        // The first steps may grow buffers (rayon's deques, the partial-sum vectors).
        for t in 0..3 {
            f.step(&w.controls[t], &w.frames[t], &w.map)
                .expect("valid frame");
        }
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for t in 3..steps {
            f.step(&w.controls[t], &w.frames[t], &w.map)
                .expect("valid frame");
        }
        ALLOCATIONS.load(Ordering::SeqCst) - before
    });
    assert_eq!(during, 0, "{during} allocations in {} steps", steps - 3);
    // Power: the counter does count (building a filter allocates its buffers).
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let _g = filter(
        FilterConfig::new(10, 1),
        Initialization::Uniform(common::arena()),
    );
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before);
}
