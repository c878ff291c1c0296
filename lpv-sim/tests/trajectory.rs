//! CSV trajectories (`lpv_sim::scenario::Trajectory`, `reference.csv`):
//! the spline interpolates its knots, is C¹ (and C²) across them, satisfies
//! its defining end conditions, reproduces a cubic exactly (not-a-knot), and
//! is held at its ends; bad files are rejected with the file and the line.

use lpv_sim::scenario::{JointBox, Reference, Scenario, SplineEnds, Trajectory};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// Knot times: strictly increasing, spans between 0.05 and 2 s.
fn knots(min: usize, max: usize) -> impl Strategy<Value = Vec<f64>> {
    (
        -5.0..5.0f64,
        prop::collection::vec(0.05..2.0f64, min - 1..max),
    )
        .prop_map(|(t0, spans)| {
            let mut t = vec![t0];
            for h in spans {
                t.push(t.last().unwrap() + h);
            }
            t
        })
}

fn ends() -> impl Strategy<Value = SplineEnds> {
    prop_oneof![Just(SplineEnds::NotAKnot), Just(SplineEnds::Clamped)]
}

/// A trajectory of `n` joints through random values at times `t`.
fn trajectory(n: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>, SplineEnds)> {
    knots(2, 12).prop_flat_map(move |t| {
        let m = t.len();
        (Just(t), prop::collection::vec(-2.0..2.0f64, m * n), ends())
    })
}

fn eval(tr: &Trajectory, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = tr.n_joints();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    tr.eval(t, &mut q, &mut qd, &mut qdd);
    (q, qd, qdd)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// The spline passes through every knot, and its derivatives agree on
    /// both sides of every interior knot (C¹, and C² for these end conditions).
    #[test]
    fn interpolates_and_is_c1_and_c2((t, q, ends) in trajectory(3)) {
        let n = 3;
        let m = t.len();
        let tr = Trajectory::from_knots("prop", t.clone(), q.clone(), n, ends).unwrap();
        let scale = q.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for k in 0..m {
            let (qk, _, _) = eval(&tr, t[k]);
            for j in 0..n {
                prop_assert!((qk[j] - q[k * n + j]).abs() <= 1e-12 * scale, "knot {k} joint {j}");
            }
        }
        for (k, tk) in t.iter().enumerate().take(m - 1).skip(1) {
            let d = 1e-9;
            let (ql, vl, al) = eval(&tr, tk - d);
            let (qr, vr, ar) = eval(&tr, tk + d);
            for j in 0..n {
                // The one-sided limits, to first order in d.
                let tol_v = 1e-7 * (1.0 + vl[j].abs()) + 2.0 * d * (al[j].abs() + ar[j].abs());
                prop_assert!((vl[j] - vr[j]).abs() <= tol_v, "q' jumps at knot {k}: {} vs {}", vl[j], vr[j]);
                prop_assert!((al[j] - ar[j]).abs() <= 1e-5 * (1.0 + al[j].abs()), "q'' jumps at knot {k}: {} vs {}", al[j], ar[j]);
                prop_assert!((ql[j] - qr[j]).abs() <= 1e-8 * (1.0 + vl[j].abs()));
            }
        }
    }

    /// Before the first knot and after the last the positions are held with
    /// zero velocity and acceleration; clamped ends also have zero velocity
    /// at the end knots themselves (so the held reference is C¹ there).
    #[test]
    fn holds_its_ends((t, q, ends) in trajectory(2), before in 0.0..100.0f64, after in 0.0..100.0f64) {
        let n = 2;
        let m = t.len();
        let tr = Trajectory::from_knots("prop", t.clone(), q.clone(), n, ends).unwrap();
        for (tt, k) in [(t[0] - before, 0), (t[m - 1] + after, m - 1)] {
            let (qq, v, a) = eval(&tr, tt);
            for j in 0..n {
                prop_assert_eq!(qq[j], q[k * n + j]);
                prop_assert_eq!(v[j], 0.0);
                prop_assert_eq!(a[j], 0.0);
            }
        }
        if ends == SplineEnds::Clamped {
            let d = 1e-9;
            let (_, v0, a0) = eval(&tr, t[0] + d);
            let (_, v1, a1) = eval(&tr, t[m - 1] - d);
            for j in 0..n {
                prop_assert!(v0[j].abs() <= 2.0 * d * a0[j].abs() + 1e-9);
                prop_assert!(v1[j].abs() <= 2.0 * d * a1[j].abs() + 1e-9);
            }
        }
    }

    /// Not-a-knot reproduces a cubic polynomial exactly — its value and first
    /// and second derivatives — anywhere inside the knots (≥ 4 knots; with 3
    /// it is the interpolating parabola, exact on quadratics).
    #[test]
    fn not_a_knot_reproduces_cubics(t in knots(3, 12), c in prop::collection::vec(-1.0..1.0f64, 4), u in prop::collection::vec(0.0..1.0f64, 20)) {
        let m = t.len();
        let cubic = m >= 4;
        let c3 = if cubic { c[3] } else { 0.0 };
        let t0 = t[0];
        let p = |x: f64| { let s = x - t0; c[0] + s * (c[1] + s * (c[2] + s * c3)) };
        let dp = |x: f64| { let s = x - t0; c[1] + s * (2.0 * c[2] + 3.0 * s * c3) };
        let ddp = |x: f64| { let s = x - t0; 2.0 * c[2] + 6.0 * s * c3 };
        let q: Vec<f64> = t.iter().map(|&x| p(x)).collect();
        let tr = Trajectory::from_knots("cubic", t.clone(), q, 1, SplineEnds::NotAKnot).unwrap();
        let span = t[m - 1] - t[0];
        let scale = 1.0 + span.powi(3);
        for f in u {
            let x = t[0] + f * span;
            let (a, b, cc) = eval(&tr, x);
            prop_assert!((a[0] - p(x)).abs() <= 1e-10 * scale, "q at {x}: {} vs {}", a[0], p(x));
            prop_assert!((b[0] - dp(x)).abs() <= 1e-9 * scale, "q' at {x}: {} vs {}", b[0], dp(x));
            prop_assert!((cc[0] - ddp(x)).abs() <= 1e-8 * scale, "q'' at {x}: {} vs {}", cc[0], ddp(x));
        }
    }

    /// The not-a-knot condition itself: the third derivative is the same on
    /// both sides of the second and of the next-to-last knot (≥ 4 knots), an
    /// oracle independent of the slope equations.
    #[test]
    fn not_a_knot_third_derivative_is_continuous(t in knots(4, 12), seed in prop::collection::vec(-2.0..2.0f64, 12)) {
        let m = t.len();
        let q: Vec<f64> = (0..m).map(|k| seed[k % seed.len()]).collect();
        let tr = Trajectory::from_knots("nak", t.clone(), q, 1, SplineEnds::NotAKnot).unwrap();
        // q''' on an interval from two accelerations inside it.
        let jerk = |a: f64, b: f64| {
            let (_, _, qa) = eval(&tr, a);
            let (_, _, qb) = eval(&tr, b);
            (qb[0] - qa[0]) / (b - a)
        };
        let mid = |k: usize, f: f64| t[k] + f * (t[k + 1] - t[k]);
        for (l, r) in [(0, 1), (m - 3, m - 2)] {
            let jl = jerk(mid(l, 0.25), mid(l, 0.75));
            let jr = jerk(mid(r, 0.25), mid(r, 0.75));
            prop_assert!((jl - jr).abs() <= 1e-6 * (1.0 + jl.abs()), "q''' {jl} vs {jr} at knot {r}");
        }
    }
}

/// Two knots give the straight line, three the parabola (not-a-knot).
#[test]
fn few_knots() {
    let tr = Trajectory::from_knots("2", vec![0.0, 2.0], vec![1.0, 3.0], 1, SplineEnds::NotAKnot)
        .unwrap();
    let (q, v, a) = eval(&tr, 0.5);
    assert!((q[0] - 1.5).abs() < 1e-15 && (v[0] - 1.0).abs() < 1e-15 && a[0] == 0.0);
    // y = x² through 0, 1, 3.
    let tr = Trajectory::from_knots(
        "3",
        vec![0.0, 1.0, 3.0],
        vec![0.0, 1.0, 9.0],
        1,
        SplineEnds::NotAKnot,
    )
    .unwrap();
    let (q, v, a) = eval(&tr, 2.0);
    assert!((q[0] - 4.0).abs() < 1e-14 && (v[0] - 4.0).abs() < 1e-13 && (a[0] - 2.0).abs() < 1e-13);
}

fn data_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lpvkit-traj-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn err_of(text: &str) -> String {
    Trajectory::from_csv_str(text, "traj.csv", 2, SplineEnds::NotAKnot)
        .unwrap_err()
        .to_string()
}

/// Every kind of bad file names the file and the line at fault.
#[test]
fn bad_files_name_the_file_and_line() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "t,q1,q2\n0,0,0\n1,0,0\n0.5,0,0\n",
            "line 4",
            &["not after", "0.5"],
        ),
        ("t,q1,q2\n0,0,0\n1,0,0\n1,0,0\n", "line 4", &["not after"]),
        (
            "t,q1,q2\n0,0,0\n1,0\n",
            "line 3",
            &["2 columns", "expected 3"],
        ),
        ("t,q1\n0,0\n1,0\n", "line 1", &["header has 2 columns"]),
        (
            "t,q1,q2\n0,0,0\n1,NaN,0\n",
            "line 3",
            &["column q1", "finite"],
        ),
        (
            "t,q1,q2\n0,0,0\n1,0,inf\n",
            "line 3",
            &["column q2", "finite"],
        ),
        (
            "t,q1,q2\n0,0,0\n1,0,abc\n",
            "line 3",
            &["column q2", "`abc` is not a number"],
        ),
        ("t,q1,q2\n0,0,0\n", "line 2", &["1 data row", "at least 2"]),
        ("# only a comment\n\nt,q1,q2\n", "line 3", &["0 data row"]),
        ("0,0,0\n1,0,0\n", "line 1", &["header", "found numbers"]),
        ("", "traj.csv", &["empty"]),
        ("# c\n\nt,q1,q2\n# c\n0,0,0\n\n1,x,0\n", "line 7", &["`x`"]),
    ];
    for (text, line, words) in cases {
        let e = err_of(text);
        assert!(e.contains("traj.csv"), "{e}");
        assert!(e.contains(line), "{e} does not say {line}");
        for w in *words {
            assert!(e.contains(w), "{e} does not say {w}");
        }
    }
    // Comments, blank lines and blanks around fields are fine.
    let ok = Trajectory::from_csv_str(
        "# planner output\n t , q1, q2 \n\n0, 0.1, -0.2\n 1.5 ,0.3,0.4\n",
        "ok.csv",
        2,
        SplineEnds::Clamped,
    )
    .unwrap();
    assert_eq!(ok.t, vec![0.0, 1.5]);
    assert_eq!(ok.q, vec![0.1, -0.2, 0.3, 0.4]);
    // A missing file.
    let e = Trajectory::from_csv_file(Path::new("no/such/traj.csv"), 2, SplineEnds::NotAKnot)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no/such/traj.csv") && e.contains("cannot read"),
        "{e}"
    );
}

fn head_box() -> JointBox {
    JointBox {
        lower: vec![-75f64.to_radians(), -60f64.to_radians()],
        upper: vec![75f64.to_radians(), 45f64.to_radians()],
    }
}

/// `reference.csv = "file.csv"` (exactly that key path), relative to the
/// scenario file; the scenario's reference and its derivatives are the
/// spline's, the initial pose defaults to the trajectory's at t = 0, and a
/// bad CSV is an error naming the scenario, the key, the CSV and the line.
#[test]
fn scenarios_take_a_csv_reference() {
    let dir = data_dir("scenario");
    std::fs::create_dir_all(dir.join("traj")).unwrap();
    std::fs::write(
        dir.join("traj/path.csv"),
        "t, q1, q2\n-1, 0.2, 0.1\n0, 0.2, 0.1\n1, 0.4, 0.0\n2, 0.3, -0.2\n4, 0.0, 0.0\n",
    )
    .unwrap();
    let scen = dir.join("s.toml");
    std::fs::write(&scen, "duration = 5.0\nreference.csv = \"traj/path.csv\"\n").unwrap();
    let s = Scenario::from_file(&scen, &head_box()).unwrap();
    let Reference::Csv(tr) = &s.reference else {
        panic!("not a CSV reference")
    };
    assert_eq!(s.n_joints(), 2);
    assert_eq!(s.initial_q, vec![0.2, 0.1]);
    let mut r = [0.0; 2];
    let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    for t in [0.0, 0.3, 1.0, 2.5, 4.0, 6.0] {
        s.reference_into(t, &mut r);
        s.reference_derivatives_into(t, &mut q, &mut qd, &mut qdd);
        let (a, b, c) = eval(tr, t);
        assert_eq!(r.to_vec(), a);
        assert_eq!((q.to_vec(), qd.to_vec(), qdd.to_vec()), (a, b, c));
    }
    // The [reference] table form and the clamped ends.
    std::fs::write(
        &scen,
        "duration = 5.0\n[initial]\nq = [0, 0]\n[reference]\ncsv = \"traj/path.csv\"\nspline = \"clamped\"\n",
    )
    .unwrap();
    let s = Scenario::from_file(&scen, &head_box()).unwrap();
    assert_eq!(s.initial_q, vec![0.0, 0.0]);
    let Reference::Csv(tr) = &s.reference else {
        panic!()
    };
    assert_eq!(tr.ends, SplineEnds::Clamped);

    // Errors.
    let bad = |toml: &str, csv: Option<&str>, words: &[&str]| {
        if let Some(c) = csv {
            std::fs::write(dir.join("traj/bad.csv"), c).unwrap();
        }
        std::fs::write(&scen, toml).unwrap();
        let e = Scenario::from_file(&scen, &head_box())
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.toml"), "{e}");
        for w in words {
            assert!(e.contains(w), "{e} does not say {w}");
        }
    };
    bad(
        "duration = 5.0\nreference.csv = \"traj/bad.csv\"\n",
        Some("t,q1,q2\n0,0,0\n1,0,0\n2,0\n"),
        &["reference.csv", "bad.csv", "line 4", "2 columns"],
    );
    bad(
        "duration = 5.0\nreference.csv = \"traj/bad.csv\"\n",
        Some("t,q1,q2,q3\n0,0,0,0\n1,0,0,0\n"),
        &["reference.csv", "bad.csv", "line 1", "header has 4 columns"],
    );
    bad(
        "duration = 5.0\nreference.csv = \"traj/missing.csv\"\n",
        None,
        &["reference.csv", "missing.csv", "not a readable file"],
    );
    bad(
        "duration = 5.0\nreference.csv = \"traj\"\n",
        None,
        &["reference.csv", "not a readable file"],
    );
    bad(
        "duration = 5.0\n[reference]\ncsv = \"traj/path.csv\"\nq = [\"t\", \"t\"]\n",
        None,
        &["key `reference`", "both"],
    );
    bad(
        "duration = 5.0\n[reference]\ncsv = \"traj/path.csv\"\nspline = \"natural\"\n",
        None,
        &["reference.spline", "natural"],
    );
    bad(
        "duration = 5.0\n[reference]\n",
        None,
        &["key `reference`", "needs"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

const GOOD_CSV: &str =
    "# planner\nt, q1, q2\n0, 0.1, -0.2\n0.5, 0.2, -0.1\n1.0, 0.25, 0.0\n1.5, 0.2, 0.1\n";

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// Mutated CSV text (bytes replaced, inserted or deleted): never a panic;
    /// a rejection names the file, and a line when it is about one.
    #[test]
    fn mutated_csv_never_panics(edits in prop::collection::vec((0usize..200, any::<u8>(), 0u8..3), 1..6), ends in ends()) {
        let mut b = GOOD_CSV.as_bytes().to_vec();
        for (pos, byte, op) in edits {
            let p = pos % (b.len() + 1);
            match op {
                0 if p < b.len() => b[p] = byte,
                1 => b.insert(p, byte),
                _ if p < b.len() => { b.remove(p); }
                _ => {}
            }
        }
        let text = String::from_utf8_lossy(&b);
        match Trajectory::from_csv_str(&text, "traj.csv", 2, ends) {
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("traj.csv"), "{}", msg);
            }
            Ok(tr) => {
                let (t0, t1) = tr.span();
                for t in [t0, 0.5 * (t0 + t1), t1, t1 + 1.0] {
                    let (q, v, a) = eval(&tr, t);
                    prop_assert!(q.iter().chain(&v).chain(&a).all(|x| x.is_finite()));
                }
            }
        }
    }
}
