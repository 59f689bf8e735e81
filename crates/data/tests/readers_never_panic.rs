//! Property tests: every reader returns `Ok` or `Err` on any input, never panics; the native
//! format round-trips every valid dataset to the bit.
//!
//! Inputs: arbitrary bytes; MRCLAM-like text generated here, then truncated and garbled; and, when
//! `MCL_DATA_DIR` is set, truncated and garbled windows of the real MRCLAM files (read at test
//! time only, never stored).

use mcl_data::{
    Controls, Dataset, Detection, Landmark, MeasurementFrame, MrclamFlavor, MrclamSource,
    NativeFiles, SourceFile, TimedPose, VelocityCommand, native, parse_mrclam, parse_native,
};
use proptest::prelude::*;

const NAMES: [&str; 5] = [
    "Barcodes.dat",
    "Landmark_Groundtruth.dat",
    "Robot1_Odometry.dat",
    "Robot1_Measurement.dat",
    "Robot1_Groundtruth.dat",
];

fn run_mrclam(files: &[Vec<u8>; 5], csv: bool) {
    let names: Vec<String> = NAMES
        .iter()
        .map(|n| {
            if csv {
                n.replace(".dat", ".csv")
            } else {
                n.to_string()
            }
        })
        .collect();
    let f = |i: usize| SourceFile {
        name: &names[i],
        bytes: &files[i],
        flavor: MrclamFlavor::from_name(&names[i]),
    };
    let src = MrclamSource {
        barcodes: f(0),
        landmarks: f(1),
        odometry: f(2),
        measurements: f(3),
        ground_truth: Some(f(4)),
    };
    if let Ok((d, r)) = parse_mrclam(&src, 1, "p") {
        // Whatever the reader accepts is a valid dataset, and its report adds up.
        d.validate().expect("accepted dataset is valid");
        assert_eq!(r.landmark_detections, d.detection_count());
        let skipped: usize = r.skipped_where(|_| true);
        assert!(r.landmark_detections + skipped >= r.measurement_rows);
        let _ = r.to_string();
    }
}

fn run_native(files: &[Vec<u8>; 5]) {
    let nf = NativeFiles {
        manifest: &files[0],
        landmarks: &files[1],
        controls: &files[2],
        measurements: &files[3],
        ground_truth: Some(&files[4]),
    };
    if let Ok(d) = parse_native(&nf) {
        d.validate().expect("accepted dataset is valid");
    }
    let nf = NativeFiles {
        ground_truth: None,
        ..nf
    };
    let _ = parse_native(&nf);
}

/// MRCLAM-like text: the real layout (4 `#` lines, TAB + padding, ` \r\n`), plausible values.
fn mrclam_text() -> impl Strategy<Value = [Vec<u8>; 5]> {
    let header = "# UTIAS Multi-Robot Cooperative Localization and Mapping Dataset\r\n# produced by test\r\n# Data Fomat:\r\n# Time [s]    a    b    c \r\n";
    (
        prop::collection::vec((0.0f64..0.1, -0.4f64..0.4, 1u64..200), 1..40),
        prop::collection::vec((0usize..8, 0.5f64..8.0, -0.6f64..0.6, 0u64..3), 1..30),
        prop::collection::vec(
            (
                -5.0f64..5.0,
                -5.0f64..5.0,
                -std::f64::consts::PI..std::f64::consts::PI,
                1u64..30,
            ),
            1..40,
        ),
    )
        .prop_map(move |(odo, meas, gt)| {
            let barcodes_table = [(1, 5), (2, 14), (6, 63), (7, 81), (8, 7), (9, 70)];
            let mut b = header.to_string();
            for (s, c) in barcodes_table {
                b.push_str(&format!("{s:3} \t {c:3} \r\n"));
            }
            let mut l = header.to_string();
            for (i, s) in [6, 7, 8].iter().enumerate() {
                l.push_str(&format!(
                    "{s:3} \t {:.8} \t {:.8} \t 0.00003949 \t 0.00059654 \r\n",
                    i as f64 * 0.7,
                    -4.0 + i as f64
                ));
            }
            let mut t = 1_248_446_188_323u64;
            let mut o = header.to_string();
            for (v, w, dt) in odo {
                t += dt;
                o.push_str(&format!(
                    "{}.{:03} \t {v:6.3} \t {w:6.3} \r\n",
                    t / 1000,
                    t % 1000
                ));
            }
            let mut t = 1_248_446_189_249u64;
            let mut m = header.to_string();
            let codes = [5, 14, 63, 81, 7, 70, 99, 41];
            for (k, r, bearing, dt) in meas {
                t += dt * 229;
                m.push_str(&format!(
                    "{}.{:03} \t {:3} \t {r:6.3} \t {bearing:6.3} \r\n",
                    t / 1000,
                    t % 1000,
                    codes[k]
                ));
            }
            let mut t = 1_248_446_182_116u64;
            let mut g = header.to_string();
            for (x, y, th, dt) in gt {
                t += dt * 16;
                g.push_str(&format!(
                    "{}.{:03} \t {x:.8} \t {y:.8} \t {th:.8} \r\n",
                    t / 1000,
                    t % 1000
                ));
            }
            [b, l, o, m, g].map(String::into_bytes)
        })
}

/// A garbling: truncate, overwrite bytes, insert bytes, or delete a range.
#[derive(Clone, Debug)]
enum Garble {
    Truncate(usize),
    Overwrite(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
}

fn garble() -> impl Strategy<Value = Garble> {
    let interesting = prop::sample::select(vec![
        b'\t', b' ', b'\r', b'\n', b'#', b',', b'.', b'-', b'e', b'0', b'9', b'"', 0xff, 0xc3, b'N',
    ]);
    prop_oneof![
        any::<usize>().prop_map(Garble::Truncate),
        (any::<usize>(), interesting.clone()).prop_map(|(i, b)| Garble::Overwrite(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Garble::Overwrite(i, b)),
        (
            any::<usize>(),
            prop::sample::select(vec![
                b"NaN".to_vec(),
                b"inf".to_vec(),
                b"-1e309".to_vec(),
                b"\r\n".to_vec(),
                b"\n1 2".to_vec(),
                b" 99999999999999999999 ".to_vec(),
                b"0.".to_vec(),
                "é".as_bytes().to_vec(),
            ])
        )
            .prop_map(|(i, s)| Garble::Insert(i, s)),
        (any::<usize>(), 0usize..200).prop_map(|(i, n)| Garble::Delete(i, n)),
    ]
}

fn apply(bytes: &mut Vec<u8>, g: &Garble) {
    let n = bytes.len();
    match g {
        Garble::Truncate(i) => bytes.truncate(if n == 0 { 0 } else { i % (n + 1) }),
        Garble::Overwrite(i, b) if n > 0 => bytes[i % n] = *b,
        Garble::Overwrite(..) => {}
        Garble::Insert(i, s) => {
            let at = i % (n + 1);
            bytes.splice(at..at, s.iter().copied());
        }
        Garble::Delete(i, len) if n > 0 => {
            let at = i % n;
            let end = (at + len).min(n);
            bytes.drain(at..end);
        }
        Garble::Delete(..) => {}
    }
}

fn to_csv(bytes: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(bytes);
    let mut out = String::from("a,b,c,d\n");
    for line in text.lines() {
        if line.starts_with('#') {
            continue;
        }
        out.push_str(&line.split_whitespace().collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    out.into_bytes()
}

/// A valid dataset with awkward but legal values (signed zeros, tiny and huge magnitudes).
fn dataset() -> impl Strategy<Value = Dataset> {
    // Every value within the documented bounds (mcl_data::MAX_*), at their edges too.
    let num = prop_oneof![
        -1e6f64..1e6,
        Just(0.0),
        Just(-0.0),
        Just(1e-300),
        Just(-5e-324),
        Just(mcl_data::MAX_ABS_COORDINATE),
        Just(-mcl_data::MAX_ABS_COORDINATE),
        Just(0.1 + 0.2),
    ];
    let rate = prop_oneof![
        -100.0f64..100.0,
        Just(0.0),
        Just(-0.0),
        Just(5e-324),
        Just(mcl_data::MAX_SPEED),
        Just(-mcl_data::MAX_TURN_RATE),
        Just(0.1 + 0.2),
    ];
    let nonneg = prop_oneof![
        1e-3f64..100.0,
        Just(5e-324),
        Just(1e-300),
        Just(mcl_data::MAX_RANGE),
    ];
    let t0 = prop_oneof![num.clone(), Just(1.7976931348623157e308)];
    let sig = prop::option::of(num.clone());
    (
        prop::collection::btree_set(0u32..1000, 1..6),
        prop::collection::vec((num.clone(), num.clone(), sig.clone()), 6),
        prop::bool::ANY,
        prop::collection::vec(
            (
                0.001f64..10.0,
                num.clone(),
                num.clone(),
                num.clone(),
                rate.clone(),
                rate,
            ),
            0..12,
        ),
        prop::collection::vec(
            (
                0.001f64..10.0,
                prop::collection::vec((0usize..7, nonneg, num.clone(), sig), 0..4),
            ),
            0..8,
        ),
        prop::option::of(prop::collection::vec(
            (0.001f64..10.0, num.clone(), num.clone(), num.clone()),
            0..8,
        )),
        t0,
        "[ -~]{0,20}",
    )
        .prop_map(|(ids, lm, velocity, ctl, frames, gt, t0, name)| {
            let ids: Vec<u32> = ids.into_iter().collect();
            let landmarks: Vec<Landmark> = ids
                .iter()
                .zip(lm)
                .map(|(&id, (x, y, signature))| Landmark {
                    id,
                    x,
                    y,
                    signature,
                })
                .collect();
            let mut t = -1.0;
            let mut times = |dt: f64| {
                t += dt;
                t
            };
            let controls = if velocity {
                Controls::Velocity(
                    ctl.iter()
                        .map(|&(dt, _, _, _, v, omega)| VelocityCommand {
                            t: times(dt),
                            v,
                            omega,
                        })
                        .collect(),
                )
            } else {
                Controls::Odometry(
                    ctl.iter()
                        .map(|&(dt, x, y, theta, _, _)| TimedPose {
                            t: times(dt),
                            x,
                            y,
                            theta,
                        })
                        .collect(),
                )
            };
            let mut tf = 0.0;
            let frames = frames
                .into_iter()
                .map(|(dt, dets)| {
                    tf += dt;
                    MeasurementFrame {
                        t: tf,
                        detections: dets
                            .into_iter()
                            .map(|(k, range, bearing, signature)| Detection {
                                landmark_id: (k < 6).then(|| ids[k % ids.len()]),
                                range,
                                bearing,
                                signature,
                            })
                            .collect(),
                    }
                })
                .collect();
            let mut tg = -3.0;
            let ground_truth = gt.map(|g| {
                g.into_iter()
                    .map(|(dt, x, y, theta)| {
                        tg += dt;
                        TimedPose { t: tg, x, y, theta }
                    })
                    .collect()
            });
            Dataset {
                name,
                t0,
                landmarks,
                controls,
                frames,
                ground_truth,
            }
        })
}

/// Every f64 of `d` as bits (PartialEq alone would accept −0.0 for 0.0).
fn bits(d: &Dataset) -> Vec<u64> {
    let mut out = vec![d.t0.to_bits()];
    let opt = |o: Option<f64>| o.map_or(u64::MAX - 1, f64::to_bits);
    for l in &d.landmarks {
        out.extend([l.x.to_bits(), l.y.to_bits(), opt(l.signature)]);
    }
    match &d.controls {
        Controls::Velocity(c) => c
            .iter()
            .for_each(|c| out.extend([c.t, c.v, c.omega].map(f64::to_bits))),
        Controls::Odometry(c) => c
            .iter()
            .for_each(|p| out.extend([p.t, p.x, p.y, p.theta].map(f64::to_bits))),
        _ => unreachable!(),
    }
    for f in &d.frames {
        out.push(f.t.to_bits());
        for det in &f.detections {
            out.extend([
                det.range.to_bits(),
                det.bearing.to_bits(),
                opt(det.signature),
            ]);
        }
    }
    for p in d.ground_truth.iter().flatten() {
        out.extend([p.t, p.x, p.y, p.theta].map(f64::to_bits));
    }
    out
}

fn native_files(d: &Dataset) -> [Vec<u8>; 5] {
    let files = native::to_native_files(d).expect("valid dataset writes");
    let get = |n: &str| {
        files
            .iter()
            .find(|f| f.0 == n)
            .map(|f| f.1.clone())
            .unwrap_or_default()
    };
    [
        get(native::MANIFEST),
        get(native::LANDMARKS),
        get(native::CONTROLS),
        get(native::MEASUREMENTS),
        get(native::GROUND_TRUTH),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn mrclam_arbitrary_bytes(which in 0usize..5, junk in prop::collection::vec(any::<u8>(), 0..400), base in mrclam_text(), csv in any::<bool>()) {
        let mut files = base;
        files[which] = junk;
        run_mrclam(&files, csv);
    }

    #[test]
    fn mrclam_garbled(base in mrclam_text(), edits in prop::collection::vec((0usize..5, garble()), 1..6), csv in any::<bool>()) {
        let mut files = base;
        if csv {
            files = files.map(|f| to_csv(&f));
        }
        for (which, g) in &edits {
            apply(&mut files[*which], g);
        }
        run_mrclam(&files, csv);
    }

    #[test]
    fn generated_mrclam_text_reads(base in mrclam_text()) {
        // The generator is realistic: unmodified, its text is accepted (so the garbling tests
        // start from valid input and exercise deep paths, not just the first line).
        let names = NAMES;
        let f = |i: usize| SourceFile { name: names[i], bytes: &base[i], flavor: MrclamFlavor::Dat };
        let src = MrclamSource { barcodes: f(0), landmarks: f(1), odometry: f(2), measurements: f(3), ground_truth: Some(f(4)) };
        let (d, r) = parse_mrclam(&src, 1, "p").unwrap();
        prop_assert_eq!(r.landmark_detections + r.skipped_where(|_| true), r.measurement_rows);
        prop_assert!(d.landmarks.len() == 3);
    }

    #[test]
    fn native_arbitrary_bytes(which in 0usize..5, junk in prop::collection::vec(any::<u8>(), 0..400), d in dataset()) {
        let mut files = native_files(&d);
        files[which] = junk;
        run_native(&files);
    }

    #[test]
    fn native_garbled(d in dataset(), edits in prop::collection::vec((0usize..5, garble()), 1..6)) {
        let mut files = native_files(&d);
        for (which, g) in &edits {
            apply(&mut files[*which], g);
        }
        run_native(&files);
    }

    #[test]
    fn native_round_trip_is_bit_exact(d in dataset()) {
        let files = native_files(&d);
        let back = parse_native(&NativeFiles {
            manifest: &files[0],
            landmarks: &files[1],
            controls: &files[2],
            measurements: &files[3],
            ground_truth: d.ground_truth.as_ref().map(|_| files[4].as_slice()),
        }).unwrap();
        prop_assert_eq!(&back, &d);
        prop_assert_eq!(bits(&back), bits(&d));
    }
}

/// The real files, garbled: only with `MCL_DATA_DIR`.
#[test]
fn real_files_garbled() {
    let Some(dir) = mcl_data::mrclam_dir_from_env(7) else {
        eprintln!("SKIPPED: MCL_DATA_DIR not set");
        return;
    };
    let real: Vec<Vec<u8>> = NAMES
        .iter()
        .map(|n| std::fs::read(dir.join(n)).expect("real file readable"))
        .collect();
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 64,
        ..ProptestConfig::default()
    });
    // Windows of the large files keep each case fast: the first `keep` bytes, then garbled.
    let strategy = (
        prop::collection::vec((0usize..5, garble()), 1..6),
        200usize..20_000,
        any::<bool>(),
    );
    runner
        .run(&strategy, |(edits, keep, csv)| {
            let mut files: [Vec<u8>; 5] = std::array::from_fn(|i| {
                let b = &real[i];
                b[..b.len().min(keep)].to_vec()
            });
            if csv {
                files = files.map(|f| to_csv(&f));
            }
            for (which, g) in &edits {
                apply(&mut files[*which], g);
            }
            run_mrclam(&files, csv);
            Ok(())
        })
        .expect("no reader panics on garbled real files");
}
