//! The design file `init` writes, section by section.

use super::limits::{
    has_choice, round_sig, Limits, PdTuning, CT_CUTOFF_HZ, CT_DAMPING, CT_HZ, DEFAULT_QD, TS,
};
use super::text::{angle, line, lines, list, qty, toml_str};
use super::{PD_BACKOFF, PD_MAX_RADIUS, PD_START_HZ, POSES};
use robot_urdf::Model;
use std::path::Path;

/// The design text for `model`, with `urdf` written as `urdf_path` and
/// `urdf_note` explaining what that path is relative to; `normalised` is the
/// reason (a design comment) for the inertia-normalised input, `None` for the
/// paper's torque input. One builder per section, in the file's order.
pub(super) fn design_text(
    model: &Model,
    lim: &Limits,
    pd: &PdTuning,
    urdf_given: &Path,
    urdf_path: &str,
    urdf_note: &str,
    normalised: Option<&str>,
) -> String {
    let n = model.joint_names().len();
    [
        header(model, lim, urdf_given),
        robot_section(model, urdf_path, urdf_note),
        model_section(n, lim, normalised),
        scheduling_section(),
        observer_section(),
        controller_section(n, lim, normalised.is_some()),
        pd_section(lim, pd),
        computed_torque_section(),
    ]
    .concat()
}

/// The comment at the top: the chain, the conventions, the joints, and
/// the limits init chose where the URDF has none usable.
fn header(model: &Model, lim: &Limits, urdf_given: &Path) -> String {
    let mut s = String::new();
    let names = model.joint_names();
    let n = names.len();
    wln!(
        s,
        "# Starting design for the {n}-joint chain {} -> {} of {}, written by `lpvkit init`.",
        model.base_link(),
        model.tip_link(),
        urdf_given.display()
    );
    wln!(
        s,
        "# Every value is a default to edit (designs/tiago_head.toml has the paper's values).\n\
         #\n\
         # Quantities are SI numbers or strings with a unit (\"-75 deg\", \"3 rad/s\", \"6 N*m\",\n\
         # \"10 ms\"); a per-joint quantity is one value for every joint or an array with one\n\
         # per joint, in chain order. The state is x = [qd1..qd{n}, q1..q{n}] (Eq. 3).\n\
         # Joints: {}.",
        names
            .iter()
            .enumerate()
            .map(|(i, j)| format!("{} = {j}", i + 1))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (j, what, chosen) in &lim.chosen {
        wln!(
            s,
            "# Joint `{j}` has no usable {what} in the URDF; init chose {chosen}."
        );
    }
    s
}

/// A section of the design file: a blank line, then its `[header]`.
fn section(header: &str) -> String {
    let mut s = String::new();
    wln!(s, "\n[{header}]");
    s
}

/// `[robot]`: the URDF (written as `urdf_path`, `urdf_note` saying
/// relative to what) and the chain's base and tip.
fn robot_section(model: &Model, urdf_path: &str, urdf_note: &str) -> String {
    let mut s = section("robot");
    wln!(s, "# {urdf_note}");
    lines(
        &mut s,
        &[
            ("urdf", &toml_str(urdf_path), "the URDF (plain, no xacro)"),
            (
                "base",
                &toml_str(model.base_link()),
                "frame {0}: the fixed link the chain starts at",
            ),
            ("tip", &toml_str(model.tip_link()), "the chain's last link"),
            (
                "gravity",
                "[0, 0, \"-9.81 m/s^2\"]",
                "in the base frame: edit if the base is not upright",
            ),
        ],
    );
    s
}

/// `[model]` for `n` joints: Ts, the delay, the state box and limits from
/// `lim`, the outputs, and the input scheme (`normalised`: the reason for the
/// inertia-normalised input).
fn model_section(n: usize, lim: &Limits, normalised: Option<&str>) -> String {
    let vel: Vec<String> = (1..=n).map(|i| format!("qd{i}")).collect();
    let pos: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
    let quoted = |v: &[String]| -> Vec<String> { v.iter().map(|s| toml_str(s)).collect() };
    let mut s = section("model");
    lines(
        &mut s,
        &[
            (
                "ts",
                "\"10 ms\"",
                "sampling time Ts of the discrete model and the controller (Sec. 6.1)",
            ),
            (
                "delay",
                "\"0 ms\"",
                "measurement-to-torque delay, a multiple of Ts: \"10 ms\" if the torque computed from y(k) acts one period later (a ROS control loop)",
            ),
            (
                "delay_compensation",
                "\"predictor\"",
                "with delay > 0: \"predictor\" (the delay-free gains on the estimate forwarded by d periods) or \"augmented\" (controller LMIs on [x; u(k-1); ...; u(k-d)]); see docs/delay.md",
            ),
        ],
    );
    let ang = |v: &[f64]| list(&v.iter().map(|x| angle(*x)).collect::<Vec<_>>());
    let box_note = if has_choice(lim, "position limits") {
        "URDF lower limits; one turn for continuous joints and ranges beyond a turn (see the top)"
            .to_string()
    } else {
        "URDF lower position limits (state box, Table 2 style)".to_string()
    };
    lines(
        &mut s,
        &[
            ("q_min", &ang(&lim.q_min), &box_note),
            (
                "q_max",
                &ang(&lim.q_max),
                "URDF upper position limits; narrow the box to the working range for a tighter polytope",
            ),
        ],
    );
    let vel_note = if has_choice(lim, "velocity limit") {
        format!(
            "URDF velocity limits, |qd_i| <= qd_max; {DEFAULT_QD} rad/s where the URDF has none"
        )
    } else {
        "URDF velocity limits: |qd_i| <= qd_max (qd_min defaults to -qd_max)".to_string()
    };
    line(
        &mut s,
        "qd_max",
        &list(
            &lim.qd_max
                .iter()
                .map(|v| qty(*v, "rad/s"))
                .collect::<Vec<_>>(),
        ),
        &vel_note,
    );
    let tau_note = if has_choice(lim, "effort limit") {
        "URDF effort limits, the saturation of Eq. (29); chosen from G and M where the URDF has none (see the top)".to_string()
    } else {
        "URDF effort limits: |tau_i| <= tau_max, the saturation of Eq. (29)".to_string()
    };
    line(
        &mut s,
        "tau_max",
        &list(
            &lim.tau_max
                .iter()
                .map(|v| qty(*v, "N*m"))
                .collect::<Vec<_>>(),
        ),
        &tau_note,
    );
    let mut measured = quoted(&vel);
    measured.extend(quoted(&pos));
    lines(
        &mut s,
        &[
            (
                "measured",
                &list(&measured),
                "y = C x (Eq. 14): every velocity and position; drop the velocities you do not measure",
            ),
            (
                "regulated",
                &list(&quoted(&pos)),
                "C_r: the joint positions track the reference q_r (Eq. 23)",
            ),
        ],
    );
    // `normalised` carries the reason `run` chose the inertia-normalised input.
    if let Some(reason) = normalised {
        wln!(s, "{reason}");
        wln!(
            s,
            "# The controller's input is a joint acceleration v (rad/s^2), mapped to torque at the\n\
             # estimate by tau = M(q) v + G(q) + n(q, qd) - tau_F from the URDF: the model in v is N\n\
             # decoupled double integrators, one polytope vertex whatever N. \"torque\" is the paper's\n\
             # u = tau, scheduled on M^-1 and the Coriolis terms (2^O(N^2) vertices for N > 2)."
        );
        lines(
            &mut s,
            &[
                ("input", "\"inertia_normalised\"", "or \"torque\" (the paper's u = tau, Eq. 3)"),
                (
                    "nle_compensation",
                    "true",
                    "add the Coriolis/centrifugal torques n(q, qd); false leaves them to the disturbance observer",
                ),
            ],
        );
    }
    s
}

/// `[scheduling]` with its `bounds` and `exactness` tables: the automatic
/// embedding (Eq. 4).
fn scheduling_section() -> String {
    let mut s = section("scheduling");
    wln!(
        s,
        "# \"auto\": every non-constant entry of -M^-1 C(q, qd) and M^-1 over the state box becomes a\n\
         # scheduling parameter (2^nPhi polytope vertices); run `lpvkit model --design THIS_FILE` to\n\
         # see them. For more than two joints that is many vertices: switch to mode = \"user\" with\n\
         # your own parameters, a and b (see designs/tiago_head.toml)."
    );
    lines(
        &mut s,
        &[
            (
                "mode",
                "\"auto\"",
                "\"user\" takes param, a and b from this file (Eq. 4)",
            ),
            (
                "max_vertices",
                "64",
                "warn above this many polytope vertices",
            ),
        ],
    );

    wln!(s, "\n[scheduling.bounds]");
    lines(
        &mut s,
        &[
            (
                "samples",
                "20000",
                "dense samples of the state box for the parameter bounds",
            ),
            (
                "starts",
                "4",
                "local (compass-search) refinements per parameter and direction",
            ),
        ],
    );

    wln!(s, "\n[scheduling.exactness]");
    lines(
        &mut s,
        &[
            (
                "samples",
                "200",
                "random states of the model's exactness report",
            ),
            ("seed", "1", "seed of those states"),
        ],
    );
    s
}

/// `[observer]`: the noise levels of Sec. 6.1 and the RUIO's options.
fn observer_section() -> String {
    let mut s = section("observer");
    lines(
        &mut s,
        &[
            (
                "sigma_p",
                "\"1e-4 rad\"",
                "position sensor noise std (Sec. 6.1); R_o = sigma^2 of each measured output",
            ),
            ("sigma_v", "\"3e-4 rad/s\"", "velocity sensor noise std (Sec. 6.1)"),
            (
                "process_noise_qd",
                "\"3e-4 rad/s\"",
                "per-step velocity process noise std, per joint: Q_o = diag(sigma_qd^2.., sigma_q^2..)",
            ),
            ("process_noise_q", "\"1e-4 rad\"", "per-step position process noise std, per joint"),
            (
                "polya_r",
                "2",
                "Polya degree of Eq. (21): C(h+r-1, r) LMIs over h vertices (paper: 5 with h = 4)",
            ),
            (
                "formulation",
                "\"per_vertex\"",
                "one E_n per vertex; \"single_e\" = Eq. (16b) as printed",
            ),
            (
                "unknown_input",
                "\"measured_velocity\"",
                "decouple the torques of joints whose velocity is measured (here: all); \"all\" = R_n = B_n",
            ),
            (
                "speed_factor",
                "10",
                "observer disc edge this many times faster than the fastest controller pole (Sec. 6.1)",
            ),
        ],
    );
    s
}

/// `[controller]` for `n` joints: the Bryson weights of Eq. (26) from
/// `lim`, the LMI regions and shifting, with the arms' choices when the
/// input is inertia-normalised (`normalised`).
fn controller_section(n: usize, lim: &Limits, normalised: bool) -> String {
    let mut s = section("controller");
    wln!(
        s,
        "# Weighted Bryson rule (Eq. 26): Q_c = diag(delta_q / d_q^2), R_c = diag(delta_r / d_r^2),\n\
         # d_q and d_r the largest admissible values (here the state box and the torque limits)."
    );
    let mut dq_w = vec!["0.99".to_string(); n];
    dq_w.extend(vec!["0.01".to_string(); n]);
    line(
        &mut s,
        "delta_q",
        &list(&dq_w),
        "weights per state [qd; q], Table 4's pattern: velocities 0.99, positions 0.01",
    );
    let mut dq: Vec<String> = lim.qd_max.iter().map(|v| qty(*v, "rad/s")).collect();
    dq.extend(
        lim.q_min
            .iter()
            .zip(&lim.q_max)
            .map(|(a, b)| angle(a.abs().max(b.abs()))),
    );
    lines(
        &mut s,
        &[
            (
                "d_q",
                &list(&dq),
                "max |qd_i| = qd_max, max |q_i| = max(|q_min|, |q_max|)",
            ),
            (
                "delta_r",
                &list(&vec!["0.9".to_string(); n]),
                "weights per joint torque (Table 4: 0.9)",
            ),
        ],
    );
    if normalised {
        wln!(
            s,
            "# d_r (admissible accelerations, rad/s^2) defaults to tau_max_i / max M_ii over the box"
        );
        line(
            &mut s,
            "feedforward",
            "\"trajectory\"",
            "add K_qd qd_r + qdd_r to u = -K x + S q_r (Eq. 24) to track moving references; \"none\": the paper's law",
        );
    } else {
        line(
            &mut s,
            "d_r",
            &list(
                &lim.tau_max
                    .iter()
                    .map(|v| qty(*v, "N*m"))
                    .collect::<Vec<_>>(),
            ),
            "max |tau_i| = tau_max",
        );
    }
    if normalised {
        // Table 4's weights make the position pole slow (sqrt(Q_q/Q_qd) ≈
        // 0.05 rad/s over a ±2π box): the slow edge of the region sets the
        // position bandwidth instead (measured: 20 s lets a tip payload
        // deflect a wrist by 3.7° and the pose come back over 10 s).
        line(
            &mut s,
            "settling_time",
            "[\"0.1 s\", \"2 s\"]",
            "closed-loop settling-time range [fastest, slowest]; the paper's 0.5-20 s holds an arm's pose too softly",
        );
    } else {
        line(
            &mut s,
            "settling_time",
            "[\"0.5 s\", \"20 s\"]",
            "closed-loop settling-time range [fastest, slowest] (Sec. 6.1)",
        );
    }
    line(
        &mut s,
        "kappa",
        "\"2 %\"",
        "settling band of that settling time (Sec. 6.1)",
    );
    if normalised {
        // With 0.1-2 s the paper's -1.3 leaves the slow and fast regions
        // 2.6 1/s of a 37 1/s range in common: each joint's two-region
        // problem (one Y) is then nearly infeasible (Clarabel: almost
        // solved, LMIs off by 5e-6); measured on arm6 and arm7, -3 to -8
        // still miss the margin on some joint and -10 is certified on both
        // (docs/arms.md, "Shifting on the arms"). Without shifting p is
        // not used (one region over the whole range).
        line(
            &mut s,
            "overlap_p",
            "-10",
            "overlap p of the regions, Eq. (31): lower = more overlap (Sec. 6.1: -1.3 for 0.5-20 s; -1.3 is too little overlap for 0.1-2 s)",
        );
    } else {
        line(
            &mut s,
            "overlap_p",
            "-1.3",
            "overlap p of the regions, Eq. (31): lower = more overlap (Sec. 6.1: -1.3)",
        );
    }
    line(
        &mut s,
        "polya_r",
        "2",
        "Polya degree of Eq. (34) (paper: 3 with 4 vertices); raise it if synthesis is infeasible",
    );
    // Per-joint shifting is certified with this overlap, but measured
    // stiffer than the single region and more often at the torque limit
    // (docs/arms.md, "Shifting on the arms"): off by default.
    line(
        &mut s,
        "shifting",
        if normalised { "false" } else { "true" },
        if normalised {
            "true: one shifting parameter psi_i per joint (Eqs. 28, 30), each shifting only its own joint's gains (2 regions per joint; certified with overlap_p = -10, see docs/arms.md)"
        } else {
            "one shifting parameter psi_i per joint (Eqs. 28, 30): 2^N regions"
        },
    );
    line(
        &mut s,
        "coordinates",
        if normalised { "\"balanced\"" } else { "\"plant\"" },
        "coordinates of the controller LMIs: \"plant\" (rad, N*m) or \"balanced\" (an exact rescaling that conditions arms whose joints differ much in inertia and torque)",
    );
    if normalised {
        // The vertex form certifies the paper's overlap too, but measured
        // no less often at the torque limit (docs/arms.md, "Vertex Lyapunov
        // matrices"): the common form stays the default.
        line(
            &mut s,
            "lyapunov",
            "\"common\"",
            "Lyapunov function of the shifting certificate: \"common\" (one Y for both regions, Eqs. 32-34) or \"vertex\" (one S_i per region, a common slack G; certifies overlap_p = -1.3 too, see docs/arms.md)",
        );
    }
    wln!(
        s,
        "\n# Static comparison controllers (Sec. 6.2.3), one LMI region each, for example:\n\
         # [controller.static.fast]\n\
         # settling_time = [\"0.5 s\", \"1 s\"]"
    );
    s
}

/// `[baselines.pd]`: the PD gains `pd` tuned on the box of `lim`, and how.
fn pd_section(lim: &Limits, pd: &PdTuning) -> String {
    let mut s = section("baselines.pd");
    let centre: Vec<String> = lim
        .q_min
        .iter()
        .zip(&lim.q_max)
        .map(|(a, b)| format!("{:.3}", 0.5 * (a + b)))
        .collect();
    let inertia: Vec<String> = pd.inertia.iter().map(|m| format!("{m:.3e}")).collect();
    let backoff = if pd.radius >= PD_MAX_RADIUS {
        format!(
            "kept the bandwidth with the smallest worst radius of the 41 tried from {PD_START_HZ} Hz down by {PD_BACKOFF}x; none brought"
        )
    } else if pd.steps == 0 {
        format!("no back-off was needed from {PD_START_HZ} Hz")
    } else {
        format!(
            "started at {PD_START_HZ} Hz and backed off {} times by {PD_BACKOFF}x",
            pd.steps
        )
    };
    wln!(
        s,
        "# The joint PD of `lpvkit simulate --controller pd` (alone) and `pd-g` (plus gravity\n\
         # compensation G(q)), in SI units: K_p = p_register * p_scale, K_d = d_register * d_scale.\n\
         # Critically damped on each joint's effective inertia, the smallest 1/(M^-1)_ii over the\n\
         # box centre q = ({}) rad and the sampled poses below: {} kg*m^2,\n\
         # every joint at {} Hz: init {backoff} until the spectral radius of the linearised\n\
         # sampled loop (10 ms ZOH, gravity compensated) was below {PD_MAX_RADIUS} at the centre and at\n\
         # {POSES} sampled poses of the box: {:.4} at most. Through the inertial coupling, joint-by-joint\n\
         # gains at a higher bandwidth can make the sampled loop unstable.",
        centre.join(", "),
        inertia.join(", "),
        round_sig(pd.hz, 3),
        pd.radius
    );
    if pd.radius >= PD_MAX_RADIUS {
        wln!(
            s,
            "# WARNING: no bandwidth tried (41, from {PD_START_HZ} Hz down by {PD_BACKOFF}x) gave a radius below {PD_MAX_RADIUS}; these gains are those of the bandwidth with the smallest worst radius."
        );
    }
    let num = |v: &[f64]| list(&v.iter().map(|x| format!("{x}")).collect::<Vec<_>>());
    lines(
        &mut s,
        &[
            (
                "p_register",
                &num(&pd.kp),
                "K_p per joint, N*m/rad (with p_scale = 1)",
            ),
            (
                "d_register",
                &num(&pd.kd),
                "K_d per joint, N*m*s/rad (with d_scale = 1)",
            ),
            (
                "p_scale",
                "\"1 N*m/rad\"",
                "SI gains (the TIAGo head's servo registers need the MX-64 scales)",
            ),
            ("d_scale", "\"1 N*m*s/rad\"", "SI gains"),
        ],
    );
    s
}

/// `[baselines.computed_torque]`: the computed-torque baseline's defaults
/// and its sampled error loop's spectral radius.
fn computed_torque_section() -> String {
    let mut s = section("baselines.computed_torque");
    let w = 2.0 * std::f64::consts::PI * CT_HZ;
    let one = nalgebra::DMatrix::<f64>::identity(1, 1);
    let ct_radius =
        lpv_runtime::baselines::pd_sampled_loop_radius(&one, &[w * w], &[2.0 * CT_DAMPING * w], TS)
            .unwrap_or(f64::NAN);
    wln!(
        s,
        "# `lpvkit simulate --controller computed-torque`: tau = M(q) v + n(q, qd) from the URDF model, with\n\
         # v = qdd_r + K_d (qd_r - qd) + K_p (q_r - q), K_p = (2 pi f)^2, K_d = 2 zeta (2 pi f). On an exact\n\
         # model each joint's error is a sampled double integrator: spectral radius {ct_radius:.4} at 10 ms."
    );
    lines(
        &mut s,
        &[
            (
                "bandwidth",
                &qty(CT_HZ, "Hz"),
                "f: natural frequency of every joint's error dynamics",
            ),
            (
                "damping",
                &format!("{CT_DAMPING}"),
                "zeta: damping ratio (1 = critically damped)",
            ),
            (
                "velocity_cutoff",
                &qty(CT_CUTOFF_HZ, "Hz"),
                "filter of the position difference that estimates an unmeasured velocity",
            ),
        ],
    );
    s
}
