use super::*;

fn tiago_box() -> JointBox {
    JointBox {
        lower: vec![-75f64.to_radians(), -60f64.to_radians()],
        upper: vec![75f64.to_radians(), 45f64.to_radians()],
    }
}

#[test]
fn parses_and_evaluates() {
    let s = Scenario::from_toml_str(
        r#"
        duration = 60
        [params]
        a = 2.0
        [reference]
        q = ["0.7*q1_max*sin(0.04*t)", "a*t"]
        [force]
        magnitude = "9.81"
        angle_deg = "45*sin(0.17*t)"
        "#,
        "<test>",
        &tiago_box(),
    )
    .unwrap();
    let mut r = [0.0; 2];
    s.reference_into(10.0, &mut r);
    assert!((r[0] - 0.7 * 75f64.to_radians() * 0.4f64.sin()).abs() < 1e-14);
    assert_eq!(r[1], 20.0);
    let f = s.force_vector(0.0, [0.0, 0.0, -1.0]);
    assert!((f[2] + 9.81).abs() < 1e-12 && f[0].abs() < 1e-12);
    // 45 sin(0.17 t) degrees at t with sin = 1.
    let t = std::f64::consts::FRAC_PI_2 / 0.17;
    let f = s.force_vector(t, [0.0, 0.0, -1.0]);
    let h = 9.81 * 45f64.to_radians().sin();
    assert!((f[0] - h).abs() < 1e-9 && (f[2] + 9.81 * 45f64.to_radians().cos()).abs() < 1e-9);
}

#[test]
fn errors_name_the_key() {
    let bad = |text: &str, key: &str| {
        let e = Scenario::from_toml_str(text, "<t>", &tiago_box())
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{e} does not name {key}");
    };
    bad("duration = 1\n[reference]\nq = [\"t\"]", "reference.q");
    bad(
        "duration = 1\n[reference]\nq = [\"t\", \"zz\"]",
        "reference.q[1]",
    );
    bad("duration = -1\n[reference]\nq = [\"t\", \"t\"]", "duration");
    bad(
        "duration = 1\nfoo = 2\n[reference]\nq = [\"t\", \"t\"]",
        "foo",
    );
    bad(
        "duration = 1\n[reference]\nq = [\"t\", \"t\"]\n[force]\nmagnitude = \"1\"\npoint = 3",
        "force.point",
    );
    bad(
        "duration = 1\n[params]\nt = 1\n[reference]\nq = [\"t\", \"t\"]",
        "params.t",
    );
    // The initial state and the noise levels, each key with its unit.
    let base = "duration = 1\n[reference]\nq = [\"t\", \"t\"]\n";
    for (table, key, value, unit) in [
        ("initial", "q", "[0.1]", "2 finite numbers (rad)"),
        ("initial", "qd", "[0.0, nan]", "2 finite numbers (rad/s)"),
        ("noise", "sigma_position", "-1e-4", "≥ 0 (rad)"),
        ("noise", "sigma_velocity", "nan", "≥ 0 (rad/s)"),
    ] {
        let text = format!("{base}[{table}]\n{key} = {value}");
        bad(&text, &format!("{table}.{key}"));
        bad(&text, unit);
    }
}

/// Every shipped TIAGo scenario file parses against the TIAGo box (the
/// `arm*.toml` scenarios belong to other arms' designs and are run by
/// their tests, `tests/urdf_arm*.rs`).
#[test]
fn shipped_scenarios_parse() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        let other_arm = p
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with("arm"));
        if p.extension().is_some_and(|e| e == "toml") && !other_arm {
            let s = Scenario::from_file(&p, &tiago_box()).unwrap_or_else(|e| panic!("{e}"));
            let mut r = [0.0; 2];
            for k in 0..=(s.duration as usize) {
                s.reference_into(k as f64, &mut r);
                assert!(r.iter().all(|x| x.is_finite()), "{}", p.display());
                let f = s.force_vector(k as f64, [0.0, 0.0, -1.0]);
                assert!(f.iter().all(|x| x.is_finite()), "{}", p.display());
            }
            count += 1;
        }
    }
    assert!(count >= 5);
}
