//! Structured joint rotations against the full products, and the 2 × 2 solve.

use super::*;

/// The same model with every joint's signed permutation forgotten: the
/// algorithms then take the full 3 × 3 products.
fn without_perms(model: &Model) -> Model {
    let mut m = model.clone();
    for j in &mut m.joints {
        j.perm = None;
    }
    m
}

/// A deterministic spread of states (no RNG dependency in the lib tests).
fn states(n: usize) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut out = Vec::new();
    let mut x = 0.377_f64;
    let mut next = || {
        x = (x * 3.987 + 0.123).fract();
        4.0 * x - 2.0
    };
    out.push((vec![0.0; n], vec![0.0; n], vec![0.0; n]));
    for _ in 0..200 {
        let q = (0..n).map(|_| 2.0 * next()).collect();
        let qd = (0..n).map(|_| 3.0 * next()).collect();
        let qdd = (0..n).map(|_| 5.0 * next()).collect();
        out.push((q, qd, qdd));
    }
    out
}

/// The RNEA (so the nonlinear effects and the forward dynamics) and the
/// world-frame algorithms (CRBA, Coriolis matrix, B and C), with the
/// structured rotations of a signed-permutation joint, give the numbers
/// of the full products (compared with `==`: only an exact zero's sign
/// may differ).
#[test]
fn structured_joint_rotations_equal_the_full_products() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let mut checked = 0;
    // The shipped files' first joints are unrotated; these are not (a
    // signed permutation that is not the identity, and a full inertia).
    let turned = |rpy1: &str, rpy2: &str| {
        format!(
            r#"<robot name="turned"><link name="base"/>
            <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
              <origin xyz="0.1 -0.2 0.3" rpy="{rpy1}"/><axis xyz="0 0 1"/>
              <limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
            <link name="l1"><inertial><origin xyz="0.02 0.03 -0.05" rpy="0 0 0"/><mass value="0.7"/>
              <inertia ixx="0.011" ixy="0.002" ixz="-0.003" iyy="0.013" iyz="0.001" izz="0.009"/></inertial></link>
            <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
              <origin xyz="0 0.05 0.1" rpy="{rpy2}"/><axis xyz="0 0 1"/>
              <limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
            <link name="l2"><inertial><origin xyz="0.04 0.01 0.02" rpy="0 0 0"/><mass value="0.5"/>
              <inertia ixx="0.005" ixy="-0.001" ixz="0.0007" iyy="0.004" iyz="0.0004" izz="0.006"/></inertial></link>
            </robot>"#
        )
    };
    let h = std::f64::consts::FRAC_PI_2;
    let turned = [
        turned(&format!("{h} 0 {}", -h), &format!("{h} 0 0")),
        turned(&format!("0 {h} {h}"), "0 0 0"),
        turned(&format!("{} 0 {}", 2.0 * h, h), "0.3 0.2 0.1"),
    ];
    let mut models: Vec<(String, Model)> = turned
        .iter()
        .enumerate()
        .map(|(i, xml)| {
            let m = Model::from_urdf_str(xml, None, None).expect("turned chain");
            (format!("turned chain {i}"), m)
        })
        .collect();
    for file in [
        "tiago_head.urdf",
        "tiago_head_pal.urdf",
        "arm3.urdf",
        "arm6.urdf",
        "arm7.urdf",
    ] {
        let m = Model::from_urdf_file(format!("{dir}/{file}"), None, None).expect(file);
        models.push((file.to_string(), m));
    }
    for (file, model) in &models {
        let model = model.clone();
        assert!(
            model.joints.iter().any(|j| j.perm.is_some()),
            "{file}: no signed-permutation joint, nothing compared"
        );
        let full = without_perms(&model);
        let (mut d1, mut d2) = (Data::new(&model), Data::new(&full));
        let n = model.nv();
        for (q, qd, qdd) in states(n) {
            let a = rnea(&model, &mut d1, &q, &qd, &qdd).unwrap().clone();
            let b = rnea(&full, &mut d2, &q, &qd, &qdd).unwrap().clone();
            assert_eq!(a, b, "{file}: rnea at q = {q:?}");
            let a = crba(&model, &mut d1, &q).unwrap().clone();
            let b = crba(&full, &mut d2, &q).unwrap().clone();
            assert_eq!(a, b, "{file}: crba at q = {q:?}");
            // The bodies' world-frame inertias themselves (M sees only
            // their part about the joint axes).
            for (w1, w2) in d1.world.iter().zip(&d2.world) {
                assert_eq!(
                    (w1.rot, w1.pos, w1.m, w1.h, w1.io),
                    (w2.rot, w2.pos, w2.m, w2.h, w2.io),
                    "{file}: world-frame body at q = {q:?}"
                );
            }
            let a = coriolis_matrix(&model, &mut d1, &q, &qd).unwrap().clone();
            let b = coriolis_matrix(&full, &mut d2, &q, &qd).unwrap().clone();
            assert_eq!(a, b, "{file}: coriolis matrix at q = {q:?}");
            let (a1, a2) = coriolis_centrifugal(&model, &mut d1, &q).unwrap();
            let (a1, a2) = (a1.clone(), a2.clone());
            let (b1, b2) = coriolis_centrifugal(&full, &mut d2, &q).unwrap();
            assert_eq!((&a1, &a2), (b1, b2), "{file}: B(q), C(q) at q = {q:?}");
            let a = forward_dynamics(&model, &mut d1, &q, &qd, &qdd, None)
                .unwrap()
                .clone();
            let b = forward_dynamics(&full, &mut d2, &q, &qd, &qdd, None)
                .unwrap()
                .clone();
            assert_eq!(a, b, "{file}: forward dynamics at q = {q:?}");
            checked += 1;
        }
    }
    assert_eq!(checked, 8 * 201);
}

/// The written-out 2 × 2 solve gives the bits of `lpv_linalg::cholesky`,
/// and its error names the same pivot.
#[test]
fn the_2x2_solve_is_lpv_linalgs_cholesky_bit_for_bit() {
    let mut x = 0.61_f64;
    let mut next = || {
        x = (x * 3.731 + 0.277).fract();
        x
    };
    for k in 0..2000 {
        let (a, b, c) = (next() * 3.0, next() * 2.0 - 1.0, next() * 3.0);
        // Mostly positive definite; some not (a·c ≤ b²), some with a ≤ 0.
        let a = if k % 97 == 0 { -a } else { a };
        let m = DMatrix::from_column_slice(2, 2, &[a, b, b, c]);
        let rhs = [next() * 10.0 - 5.0, next() * 10.0 - 5.0];
        let mut want = rhs;
        let mut l = m.clone();
        let w = cholesky::factor_in_place(&mut l).map(|()| {
            cholesky::solve_in_place(&l, &mut want);
        });
        let mut got = rhs;
        let g = solve_2x2(m.as_slice(), &mut got);
        match (w, g) {
            (Ok(()), Ok(())) => {
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "M = {m}")
            }
            (Err(e), Err(Error::SingularMassMatrix { pivot, value })) => {
                assert_eq!((e.pivot, e.value.to_bits()), (pivot, value.to_bits()))
            }
            (w, g) => panic!("M = {m}: lpv_linalg {w:?}, 2 × 2 {g:?}"),
        }
    }
}

/// The restricted passes ([`coriolis_centrifugal_columns`],
/// [`crba_coriolis_centrifugal`]) write, for every column asked for, the
/// bits of the full [`coriolis_centrifugal`] and [`crba`], and leave the
/// other columns as they were.
#[test]
fn restricted_coriolis_passes_give_the_full_bits() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let mut compared = 0;
    for file in ["tiago_head.urdf", "arm3.urdf", "arm7.urdf"] {
        let model = Model::from_urdf_file(format!("{dir}/{file}"), None, None).expect(file);
        let n = model.nv();
        let (mut full, mut part) = (Data::new(&model), Data::new(&model));
        for (q, _, _) in states(n).into_iter().take(40) {
            let (b, c) = coriolis_centrifugal(&model, &mut full, &q).unwrap();
            let (b, c) = (b.clone(), c.clone());
            let m = crba(&model, &mut full, &q).unwrap().clone();
            for l in 0..n {
                // A sentinel in every entry the pass `l` must not write.
                part.coriolis_b.fill(7.0);
                part.centrifugal_c.fill(7.0);
                let (pb, pc) =
                    coriolis_centrifugal_columns(&model, &mut part, &q, |k| k == l).unwrap();
                for i in 0..n {
                    for j in 0..n {
                        let want = if j == l { c[(i, j)] } else { 7.0 };
                        assert_eq!(
                            pc[(i, j)].to_bits(),
                            want.to_bits(),
                            "{file}: C[{i},{j}], pass {l}"
                        );
                    }
                    for j in 0..n {
                        for k in j + 1..n {
                            let p = pair_index(n, j, k).unwrap();
                            let want = if k == l { b[(i, p)] } else { 7.0 };
                            assert_eq!(
                                pb[(i, p)].to_bits(),
                                want.to_bits(),
                                "{file}: B[{i},({j},{k})], pass {l}"
                            );
                        }
                    }
                }
                compared += 1;
            }
            crba_coriolis_centrifugal(&model, &mut part, &q, |_| true).unwrap();
            assert_eq!(bits(part.mass_matrix()), bits(&m), "{file}: M at q = {q:?}");
            assert_eq!(bits(part.coriolis_b()), bits(&b), "{file}: B at q = {q:?}");
            assert_eq!(
                bits(part.centrifugal_c()),
                bits(&c),
                "{file}: C at q = {q:?}"
            );
        }
    }
    assert_eq!(compared, 40 * (2 + 3 + 7));
}
