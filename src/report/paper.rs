//! The values the paper prints in Sec. 6 (Tables 3, 5, 6, 8, 9, 10 and the
//! saturation times quoted with Fig. 9), transcribed from the text so the
//! report can print ours beside them. Nothing here is computed.

/// Table 3: shifting-controller regions (k = 1…4), radii ρ.
pub const T3_CTRL_RHO: [f64; 4] = [0.0243, 0.0246, 0.0246, 0.0249];
/// Table 3: shifting-controller regions, centres σ.
pub const T3_CTRL_SIGMA: [f64; 4] = [0.9490, 0.9610, 0.9610, 0.9732];
/// Table 3: RUIO region radius ρ_o.
pub const T3_OBS_RHO: f64 = 0.2890;
/// Table 3: RUIO region centre σ_o.
pub const T3_OBS_SIGMA: f64 = 0.2990;

/// One row of a constraint-count table: (formulation, performance, Def.,
/// Pole plac., Main LMI, Main Equal., Total). `None`: the paper prints "-".
pub type CountRow = (&'static str, &'static str, u32, u32, u32, Option<u32>, u32);

/// Table 5: constraint counts of the controller synthesis.
pub const T5: [CountRow; 3] = [
    ("Standard", "Stability", 3, 16, 16, None, 35),
    ("Polya (r=3)", "LQR & No Shifting", 3, 20, 20, None, 43),
    ("Polya (r=3)", "LQR & Shifting", 3, 68, 68, None, 139),
];

/// Table 6: constraint counts of the RUIO synthesis.
pub const T6: [CountRow; 2] = [
    ("Standard", "Stability", 4, 4, 16, Some(4), 28),
    ("Polya (r=5)", "LQR", 5, 4, 57, Some(4), 70),
];

/// Table 8 scenarios, in the paper's order.
pub const T8_SCENARIOS: [&str; 3] = ["No Force", "Mass Applied", "Variant Force"];
/// Table 8 controllers, in the paper's order.
pub const T8_CONTROLLERS: [&str; 3] = ["Complete scheme", "EKF", "PD & Act. Comp."];
/// Table 8: RMSE in degrees, `[scenario][joint][controller]`.
pub const T8: [[[f64; 3]; 2]; 3] = [
    [[1.5413, 1.3146, 0.1192], [1.3196, 1.2035, 0.1545]],
    [[1.3863, 1.3166, 0.1078], [1.3085, 2.2115, 1.5209]],
    [[1.9658, 3.8871, 1.9888], [2.8069, 6.0832, 4.9082]],
];

/// Table 9 variables: q̇₁ [°/s], τ_F,1 [N·m], τ_F,2 [N·m].
pub const T9_VARIABLES: [&str; 3] = ["q̇1", "τ_F,1", "τ_F,2"];
/// Table 9 units.
pub const T9_UNITS: [&str; 3] = ["deg/s", "N·m", "N·m"];
/// Table 9: estimate RMSE under T.2 × F.2, `[variable][RUIO, EKF]`.
pub const T9: [[f64; 2]; 3] = [[0.7528, 0.8731], [0.0043, 0.0663], [0.0041, 0.0665]];

/// Table 10 scenarios.
pub const T10_SCENARIOS: [&str; 2] = ["No Force", "Half-Sinus Force"];
/// Table 10 controllers.
pub const T10_CONTROLLERS: [&str; 3] = ["Complete scheme", "Fast cont.", "Slow cont."];
/// Table 10: RMSE in degrees, `[scenario][joint][controller]`.
pub const T10: [[[f64; 3]; 2]; 2] = [
    [[17.7408, 15.6746, 32.1372], [11.1072, 9.9150, 19.5654]],
    [[19.8564, 15.6929, 33.2427], [12.4489, 9.9723, 21.2979]],
];

/// Sec. 6.2.3 / Fig. 9: time the pan actuator spends saturated under F.3, s,
/// `[complete (shifting), fast, slow]`.
pub const SATURATION_PAN_S: [f64; 3] = [0.01, 0.07, 0.27];
