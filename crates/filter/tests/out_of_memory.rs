//! A particle set too large for the memory limit is an error (`FilterError::OutOfMemory`), not
//! an abort in the allocator: an allocator that refuses every request above 1 GiB stands in
//! for `ulimit -v`. And the bytes the check reserves are the buffers' bytes.

mod common;

use common::{motion_model, normal_step, prior, sensor_model, world};
use mcl_filter::{FilterConfig, FilterError, KldConfig, ParticleFilter, ResamplePolicy};
use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, refusing any single request above 1 GiB.
struct Limited;

const LIMIT: usize = 1 << 30;

// SAFETY: forwards every call it does not refuse to the system allocator unchanged; a refusal
// returns null, which the `GlobalAlloc` contract allows.
unsafe impl GlobalAlloc for Limited {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > LIMIT {
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > LIMIT {
            return std::ptr::null_mut();
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Limited = Limited;

fn build(
    cfg: FilterConfig,
) -> Result<ParticleFilter<mcl_sampling::OdometryModel, mcl_likelihood::LandmarkModel>, FilterError>
{
    ParticleFilter::new(motion_model(), sensor_model(), cfg, prior())
}

#[test]
fn too_many_particles_for_the_memory_limit_is_an_error() {
    // 20 million particles need 1.2 GB of buffers (60 bytes each): refused at once. Without the
    // check the first column alone (160 MB) would be allocated and a later one abort.
    let n = 20_000_000;
    match build(FilterConfig::new(n, 1)) {
        Err(FilterError::OutOfMemory { particles, bytes }) => {
            assert_eq!((particles, bytes), (n, 60 * n));
            let msg = FilterError::OutOfMemory { particles, bytes }.to_string();
            assert!(msg.contains("20000000 particles (1.1 GiB)"), "{msg}");
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("a 1.2 GB set was built under a 1 GiB limit"),
    }
    // Below the limit it builds.
    assert!(build(FilterConfig::new(1_000_000, 1)).is_ok());
}

#[test]
fn the_reserved_bytes_are_the_buffers() {
    // The check's 60 bytes per particle of capacity are what `buffer_bytes` reports once every
    // buffer is in use (the gather's spare columns after the first resample; the policy
    // "always" resamples at every step); with KLD-sampling its 84 are an upper bound (the KLD
    // set's 24 bytes on top; the gather's columns need not all be allocated then).
    let w = world(3, 8, 2, None);
    let mut cfg = FilterConfig::new(5000, 2);
    cfg.policy = ResamplePolicy::always();
    let mut kld_cfg = cfg;
    kld_cfg.kld = Some(KldConfig::new(0.05, 100, 7000).expect("valid"));
    for (cfg, want, exact) in [(cfg, 60 * 5000, true), (kld_cfg, 84 * 7000, false)] {
        let mut f = build(cfg).expect("valid");
        assert!(f.buffer_bytes() <= want, "{} > {want}", f.buffer_bytes());
        for t in 0..2 {
            normal_step(&mut f, &w, t, "buffers");
        }
        let got = f.buffer_bytes();
        assert!(got <= want && (!exact || got == want), "{got} for {want}");
    }
}
