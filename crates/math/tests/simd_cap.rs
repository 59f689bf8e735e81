//! `SimdLevel::cap`: in its own test binary (its own process), since a cap holds for the whole
//! process and the other tests compare levels through `dispatch_at`.

use mcl_math::{SimdLevel, sin_cos_slice};

#[test]
fn a_cap_lowers_the_level_the_kernels_run_at_and_a_later_cap_lifts_it() {
    let cpu = SimdLevel::cpu();
    assert_eq!(SimdLevel::detect(), cpu, "no cap yet: the CPU's level");
    let x: Vec<f64> = (0..1000).map(|i| f64::from(i) * 0.37 - 150.0).collect();
    let run = || {
        let (mut s, mut c) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        sin_cos_slice(&x, &mut s, &mut c).unwrap();
        (s, c)
    };
    let wide = run();
    for max in SimdLevel::ALL {
        let now = SimdLevel::cap(max);
        assert_eq!(now, cpu.min(max), "cap({max})");
        assert_eq!(SimdLevel::detect(), now, "detect() under cap({max})");
        // `dispatch` runs at the capped level: a level above it is refused.
        assert_eq!(max.is_supported(), max <= cpu, "{max} under cap({max})");
        assert_eq!(
            SimdLevel::Avx512.is_supported(),
            now == SimdLevel::Avx512,
            "avx512 under cap({max})"
        );
        // The same bits at every level.
        assert_eq!(run(), wide, "sin_cos_slice under cap({max})");
    }
    assert_eq!(SimdLevel::cap(SimdLevel::Avx512), cpu, "lifted");
    assert_eq!(SimdLevel::detect(), cpu);
}

#[test]
fn levels_read_and_print_by_name() {
    for level in SimdLevel::ALL {
        assert_eq!(level.to_string().parse::<SimdLevel>(), Ok(level));
        assert_eq!(level.to_string(), level.name());
    }
    assert_eq!("AVX2".parse::<SimdLevel>(), Ok(SimdLevel::Avx2));
    let err = "sse4".parse::<SimdLevel>().unwrap_err();
    assert_eq!(err.name, "sse4");
    assert_eq!(
        err.to_string(),
        "`sse4` is not a vector level: expected baseline, avx2 or avx512"
    );
}
