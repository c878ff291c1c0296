//! How the LMI synthesis cost grows (issue "How the cost grows"): build,
//! solve (lowering + Clarabel) and verify time and peak heap of the shifting
//! LQR controller (Eqs. 32–34) and of the optimal RUIO (Eqs. 19–21, 35) on
//! random polytopic discrete plants, against
//!
//! - the number of vertices `h` (4 … 64, Polya r = 2, N = 2 joints),
//! - the Polya degree `r` (2 … 5, h = 4 and h = 8, N = 2),
//! - the number of joints `N` (2 … 6, h = 4, Polya r = 2),
//!
//! with a power law `t = c·xᵃ` fitted by least squares on logs (x = the sweep
//! parameter, the LMI constraint count, or the scalar unknowns) and the point
//! where one synthesis takes longer than a minute extrapolated from it. Cases
//! whose constraint count or predicted time exceeds the budget are skipped.
//!
//! The plants are random (seeded): `A₀` with spectral radius 1, `B₀`, and one
//! perturbation `±ΔA_i, ±ΔB_i` per scheduling parameter (`h = 2^{nΦ}`);
//! `n_x = 2N`, `n_u = N`, `C = I` (positions and velocities measured),
//! `C_r` = the positions. The cost depends on the dimensions and the vertex
//! count, not on where the plant came from.
//!
//! Not a criterion bench: one run per case (the solves are seconds long and
//! the sweep has to fit in minutes); it prints a table.
//!
//! Run: `cargo bench -p lpv-synth --bench scaling [-- <sweep-name filter>]`;
//! `SCALING_BUDGET_S=<s>` changes the 60 s time budget per case,
//! `SCALING_PHASES=1` prints the peak heap after build and after solve.

#![allow(clippy::print_stdout)]

use lmi_core::{Problem, SolveResult, SolverSettings, VerifyTolerances};
use lpv_model::design::ObserverFormulation;
use lpv_runtime::gains::Disc;
use lpv_synth::{
    build_controller, build_ruio, ControllerScaling, ControllerSpec, CostBound, Decoupling,
    Performance, PlantData, Relaxation, RuioScaling, RuioSpec, SynthOptions,
};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

// ---------------------------------------------------------------- peak heap

struct PeakAlloc;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

static BIGGEST: AtomicUsize = AtomicUsize::new(0);

fn grow(by: usize) {
    BIGGEST.fetch_max(by, Ordering::Relaxed);
    let now = LIVE.fetch_add(by, Ordering::Relaxed) + by;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for PeakAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded unchanged to the system allocator.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grow(layout.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded unchanged to the system allocator.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grow(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: forwarded unchanged to the system allocator.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                grow(new_size - layout.size());
            } else {
                LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}

#[global_allocator]
static GLOBAL: PeakAlloc = PeakAlloc;

/// Resets the peak to the bytes live now and returns them.
fn reset_peak() -> usize {
    let now = LIVE.load(Ordering::Relaxed);
    PEAK.store(now, Ordering::Relaxed);
    now
}

/// Resets the kernel's peak resident set (`VmHWM`) to the current one
/// (Linux: `5` into `/proc/self/clear_refs`); false where unsupported.
fn reset_rss_peak() -> bool {
    // hand the memory freed by earlier cases back to the kernel first, so
    // that the peak starts from what is live
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: glibc's malloc_trim has no preconditions.
    unsafe {
        libc::malloc_trim(0);
    }
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Peak resident set `VmHWM` in bytes (Linux), if readable.
fn rss_peak() -> Option<usize> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

// ---------------------------------------------------------------- plants

/// A random `h`-vertex discrete polytopic plant with `N` joints.
fn random_plant(seed: u64, joints: usize, h: usize) -> PlantData {
    assert!(h.is_power_of_two());
    let (nx, nu) = (2 * joints, joints);
    let np = h.trailing_zeros() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = move || rng.random_range(-1.0..1.0);
    let mut a0 = DMatrix::from_fn(nx, nx, |_, _| u());
    let rho = a0
        .clone()
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    a0 *= 1.0 / rho;
    let b0 = DMatrix::from_fn(nx, nu, |_, _| u());
    // the vertex spread grows like √nΦ: keep the polytope's size fixed
    let spread = 0.06 / (np.max(1) as f64).sqrt();
    let da: Vec<DMatrix<f64>> = (0..np)
        .map(|_| DMatrix::from_fn(nx, nx, |_, _| spread * u()))
        .collect();
    let db: Vec<DMatrix<f64>> = (0..np)
        .map(|_| DMatrix::from_fn(nx, nu, |_, _| spread * u()))
        .collect();
    let (mut a, mut b) = (vec![], vec![]);
    for n in 0..h {
        let (mut an, mut bn) = (a0.clone(), b0.clone());
        for i in 0..np {
            let s = if n >> i & 1 == 1 { 1.0 } else { -1.0 };
            an += &da[i] * s;
            bn += &db[i] * s;
        }
        a.push(an);
        b.push(bn);
    }
    let c = DMatrix::identity(nx, nx);
    let c_r = DMatrix::identity(nx, nx).rows(0, joints).into_owned();
    PlantData { a, b, c, c_r }
}

/// The shifting controller's gain sets: two loose discs (random plants are
/// not designed for the TIAGo head's tight regions).
const CTRL_REGIONS: [Disc; 2] = [
    Disc {
        sigma: 0.0,
        rho: 0.95,
    },
    Disc {
        sigma: 0.1,
        rho: 0.85,
    },
];

/// The RUIO's disc.
const RUIO_REGION: Disc = Disc {
    sigma: 0.2,
    rho: 0.75,
};

fn ctl_spec(nx: usize, nu: usize, relaxation: Relaxation) -> ControllerSpec {
    ControllerSpec {
        name: "shifting".into(),
        q_c: DMatrix::identity(nx, nx),
        r_c: DMatrix::identity(nu, nu),
        regions: CTRL_REGIONS.iter().map(|d| Some(*d)).collect(),
        relaxation,
        performance: Performance::Optimal,
        bound: CostBound::LambdaMax,
        margin: 1e-8,
        scaling: ControllerScaling::Auto,
    }
}

fn ruio_spec(nx: usize, relaxation: Relaxation) -> RuioSpec {
    RuioSpec {
        q_o: DMatrix::identity(nx, nx) * 0.1,
        r_o: DMatrix::identity(nx, nx) * 0.01,
        region: Some(RUIO_REGION),
        relaxation,
        performance: Performance::Optimal,
        formulation: ObserverFormulation::PerVertex,
        scaling: RuioScaling::Auto {
            state_range: vec![],
        },
        decoupling: Decoupling::Eliminated,
        unknown_input: vec![0],
        margin: 1e-8,
    }
}

// ---------------------------------------------------------------- cases

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Controller,
    Ruio,
}

impl Kind {
    fn label(self) -> &'static str {
        match self {
            Kind::Controller => "ctl",
            Kind::Ruio => "ruio",
        }
    }
    /// The problem's name in the sweeps' titles.
    fn problem(self) -> &'static str {
        match self {
            Kind::Controller => "controller",
            Kind::Ruio => "RUIO",
        }
    }
}

#[derive(Clone, Copy)]
struct Case {
    kind: Kind,
    joints: usize,
    h: usize,
    r: usize,
}

impl Case {
    fn label(&self) -> String {
        format!(
            "{} N={} h={} Polya r={}",
            self.kind.label(),
            self.joints,
            self.h,
            self.r
        )
    }
    /// Constraint count before building (the formulas of the builders).
    fn predicted_constraints(&self) -> usize {
        let sums = binomial(self.h + self.r - 1, self.r);
        match self.kind {
            // (32b) + per gain set (34a) and (34b)
            Kind::Controller => 1 + CTRL_REGIONS.len() * 2 * sums,
            // (21) + (19c) and (35) per vertex
            Kind::Ruio => sums + 2 * self.h,
        }
    }
}

fn binomial(n: usize, k: usize) -> usize {
    (0..k).fold(1usize, |acc, i| acc * (n - i) / (i + 1))
}

struct Row {
    case: Case,
    constraints: usize,
    unknowns: usize,
    rows: usize,
    iterations: u32,
    build: f64,
    lower: f64,
    clarabel: f64,
    setup: f64,
    verify: f64,
    total: f64,
    peak_mib: f64,
    rss_mib: Option<f64>,
    status: String,
}

fn run(case: Case, settings: &SolverSettings, tol: &VerifyTolerances) -> Row {
    let plant = random_plant(
        1000 + case.joints as u64 * 64 + case.h as u64,
        case.joints,
        case.h,
    );
    let (nx, nu) = (plant.nx(), plant.nu());
    let relaxation = Relaxation::Polya(case.r);
    let rss_ok = reset_rss_peak();
    let base = reset_peak();
    let t0 = Instant::now();
    let problem: Problem = match case.kind {
        Kind::Controller => {
            build_controller(&plant, &ctl_spec(nx, nu, relaxation))
                .expect("controller builds")
                .problem
        }
        Kind::Ruio => {
            build_ruio(&plant, &ruio_spec(nx, relaxation))
                .expect("RUIO builds")
                .problem
        }
    };
    let build = t0.elapsed().as_secs_f64();
    let peak_build = PEAK.load(Ordering::Relaxed).saturating_sub(base);
    let res = problem.solve(settings).expect("solve");
    let peak_solve = PEAK.load(Ordering::Relaxed).saturating_sub(base);
    if std::env::var_os("SCALING_PHASES").is_some() {
        println!(
            "  [peak after build {peak_build} B, after solve {peak_solve} B, biggest single allocation {} B]",
            BIGGEST.swap(0, Ordering::Relaxed)
        );
    }
    let stats = res.stats().clone();
    let (verify, status) = match &res {
        SolveResult::Solved(sol) => {
            let t = Instant::now();
            let rep = problem.verify(sol, tol).expect("verify");
            let v = t.elapsed().as_secs_f64();
            let s = if rep.passed() {
                "certified"
            } else {
                "NOT certified"
            };
            (v, format!("{} {s}", stats.status))
        }
        other => (0.0, other.to_string()),
    };
    let total = t0.elapsed().as_secs_f64();
    let peak = PEAK.load(Ordering::Relaxed).saturating_sub(base);
    let rss = if rss_ok { rss_peak() } else { None };
    let constraints = problem.counts().total();
    let unknowns = problem.n_scalars();
    drop(res);
    drop(problem);
    Row {
        case,
        constraints,
        unknowns,
        rows: stats.rows,
        iterations: stats.iterations,
        build,
        lower: stats.model_time,
        clarabel: stats.setup_time + stats.solve_time,
        setup: stats.setup_time,
        verify,
        total,
        peak_mib: peak as f64 / (1024.0 * 1024.0),
        rss_mib: rss.map(|v| v as f64 / (1024.0 * 1024.0)),
        status,
    }
}

/// Least squares of `ln y = ln c + a ln x`: `(a, c)`.
fn fit(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let n = xs.len();
    if n < 2 {
        return None;
    }
    let lx: Vec<f64> = xs.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = ys.iter().map(|v| v.max(1e-6).ln()).collect();
    let mx = lx.iter().sum::<f64>() / n as f64;
    let my = ly.iter().sum::<f64>() / n as f64;
    let sxx: f64 = lx.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let a = sxy / sxx;
    Some((a, (my - a * mx).exp()))
}

/// Theil–Sen fit of `ln y = ln c + a ln x` (median of the pairwise slopes,
/// median intercept): robust to one slow outlier, which the least squares
/// fit is not. `(a, c)`.
fn fit_robust(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let lx: Vec<f64> = xs.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = ys.iter().map(|v| v.max(1e-6).ln()).collect();
    let mut slopes = vec![];
    for i in 0..lx.len() {
        for j in i + 1..lx.len() {
            if lx[j] != lx[i] {
                slopes.push((ly[j] - ly[i]) / (lx[j] - lx[i]));
            }
        }
    }
    let a = median(&mut slopes)?;
    let mut icpt: Vec<f64> = lx.iter().zip(&ly).map(|(x, y)| y - a * x).collect();
    Some((a, median(&mut icpt)?.exp()))
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Cases always run before a time prediction may skip one.
const MIN_POINTS: usize = 3;

/// Budget per case.
const MAX_CONSTRAINTS: usize = 20_000;
const MAX_PREDICTED_S: f64 = 60.0;

/// The time budget per case, s (`SCALING_BUDGET_S` overrides it).
fn budget_s() -> f64 {
    std::env::var("SCALING_BUDGET_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(MAX_PREDICTED_S)
}

struct Sweep {
    name: String,
    param: &'static str,
    cases: Vec<(f64, Case)>,
}

impl Sweep {
    /// The sweep `name` of `param` over `values`, one case per value.
    fn over(
        name: String,
        param: &'static str,
        values: impl IntoIterator<Item = usize>,
        case: impl Fn(usize) -> Case,
    ) -> Sweep {
        Sweep {
            name,
            param,
            cases: values.into_iter().map(|v| (v as f64, case(v))).collect(),
        }
    }
}

fn header() {
    println!(
        "{:<26} {:>7} {:>8} {:>8} {:>4} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}  status",
        "case",
        "constr",
        "unknowns",
        "rows",
        "it",
        "build s",
        "lower s",
        "setup s",
        "solve s",
        "verify s",
        "total s",
        "build %",
        "peak MiB",
        "RSS MiB"
    );
}

fn print_row(r: &Row) {
    println!(
        "{:<26} {:>7} {:>8} {:>8} {:>4} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.1} {:>8.1} {:>8}  {}",
        r.case.label(),
        r.constraints,
        r.unknowns,
        r.rows,
        r.iterations,
        r.build,
        r.lower,
        r.setup,
        r.clarabel,
        r.verify,
        r.total,
        100.0 * r.build / r.total,
        r.peak_mib,
        r.rss_mib.map_or("n/a".to_string(), |v| format!("{v:.1}")),
        r.status
    );
}

fn one_minute(name: &str, fit: Option<(f64, f64)>) {
    match fit {
        Some((a, c)) if a > 0.0 => {
            let x = (MAX_PREDICTED_S / c).powf(1.0 / a);
            println!("  t ∝ {name}^{a:.2} (c = {c:.3e} s): one minute at {name} ≈ {x:.3e}");
        }
        Some((a, c)) => println!("  t ∝ {name}^{a:.2} (c = {c:.3e} s): no growth"),
        None => println!("  t vs {name}: too few points to fit"),
    }
}

fn main() {
    let opts = SynthOptions::default();
    let (settings, tol) = (opts.settings, opts.tol);
    let only: Option<String> = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .filter(|a| !a.is_empty());
    println!(
        "lpv-synth scaling bench: {} threads available; budget per case {MAX_CONSTRAINTS} constraints, {MAX_PREDICTED_S} s predicted",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    println!(
        "controller: shifting LQR, {} gain sets (discs σ/ρ = {}), (32b)+(34a)+(34b); RUIO: per-vertex E_n, Kalman-optimal, \
         decoupling eliminated, disc σ = {}, ρ = {}, one solve (no self-scaling passes)",
        CTRL_REGIONS.len(),
        CTRL_REGIONS
            .iter()
            .map(|d| format!("{}/{}", d.sigma, d.rho))
            .collect::<Vec<_>>()
            .join(", "),
        RUIO_REGION.sigma,
        RUIO_REGION.rho
    );
    println!("setup s = Clarabel's setup (in solve s); solve s = Clarabel setup + iterations; it = interior-point iterations; lower s = lmi-core's lowering to Clarabel's form; total = build + lower + solve + verify");
    let mut sweeps = vec![];
    for kind in [Kind::Controller, Kind::Ruio] {
        let case = |joints, h, r| Case { kind, joints, h, r };
        let problem = kind.problem();
        sweeps.push(Sweep::over(
            format!("vertices ({problem}, N = 2, r = 2)"),
            "h",
            [4, 8, 16, 32, 64],
            |h| case(2, h, 2),
        ));
        for h in [4usize, 8] {
            sweeps.push(Sweep::over(
                format!("Polya degree ({problem}, N = 2, h = {h})"),
                "r",
                2..=5,
                |r| case(2, h, r),
            ));
        }
        sweeps.push(Sweep::over(
            format!("joints ({problem}, h = 4, r = 2)"),
            "N",
            2..=6,
            |n| case(n, 4, 2),
        ));
    }
    // Warm-up: the first matrix product on a thread makes faer's gemm
    // (private-gemm-x86) reserve a thread-local page cache of ~960 MiB of
    // capacity, kept for the process' life (mostly never touched, so far
    // less resident). One tiny solve takes it before the cases are measured.
    let warm = run(
        Case {
            kind: Kind::Ruio,
            joints: 2,
            h: 4,
            r: 2,
        },
        &settings,
        &tol,
    );
    println!(
        "warm-up solve (not in the table): peak live heap {:.1} MiB, peak RSS {} MiB — the one-time thread-local gemm cache",
        warm.peak_mib,
        warm.rss_mib.map_or("n/a".to_string(), |v| format!("{v:.1}"))
    );
    println!("peak MiB = peak live heap bytes above those live before the case (counting allocator); RSS MiB = kernel VmHWM after resetting it (whole process)");
    let t_all = Instant::now();
    for sw in &sweeps {
        if let Some(f) = &only {
            if !sw.name.contains(f.as_str()) {
                continue;
            }
        }
        println!("\n== sweep: {}", sw.name);
        header();
        let mut done: Vec<(f64, Row)> = vec![];
        for &(x, case) in &sw.cases {
            let pc = case.predicted_constraints();
            if pc > MAX_CONSTRAINTS {
                println!(
                    "{:<26} skipped: {pc} constraints, > budget of {MAX_CONSTRAINTS}",
                    case.label()
                );
                continue;
            }
            let xs: Vec<f64> = done.iter().map(|(x, _)| *x).collect();
            let ts: Vec<f64> = done.iter().map(|(_, r)| r.total).collect();
            let robust = if xs.len() >= MIN_POINTS {
                fit_robust(&xs, &ts)
            } else {
                None
            };
            if let Some((a, c)) = robust {
                let pred = c * x.powf(a);
                if pred > budget_s() {
                    println!(
                        "{:<26} skipped: {pc} constraints, predicted {pred:.0} s (Theil–Sen fit of the cases above) > budget",
                        case.label()
                    );
                    continue;
                }
            }
            let row = run(case, &settings, &tol);
            print_row(&row);
            done.push((x, row));
        }
        let ts: Vec<f64> = done.iter().map(|(_, r)| r.total).collect();
        let xs: Vec<f64> = done.iter().map(|(x, _)| *x).collect();
        let cs: Vec<f64> = done.iter().map(|(_, r)| r.constraints as f64).collect();
        let us: Vec<f64> = done.iter().map(|(_, r)| r.unknowns as f64).collect();
        let rs: Vec<f64> = done.iter().map(|(_, r)| r.rows as f64).collect();
        let ms: Vec<f64> = done.iter().map(|(_, r)| r.peak_mib).collect();
        let bs: f64 = done.iter().map(|(_, r)| r.build).sum::<f64>();
        let tt: f64 = ts.iter().sum();
        println!(
            "  fit (least squares on logs, {} points); build share of the sweep's total time {:.1} %",
            done.len(),
            if tt > 0.0 { 100.0 * bs / tt } else { 0.0 }
        );
        one_minute(sw.param, fit(&xs, &ts));
        print!("  robust (Theil–Sen):");
        one_minute(sw.param, fit_robust(&xs, &ts));
        if sw.param != "N" {
            one_minute("constraints", fit(&cs, &ts));
        }
        one_minute("unknowns", fit(&us, &ts));
        one_minute("cone rows", fit(&rs, &ts));
        for (how, f) in [
            ("least-squares", fit(&cs, &ts)),
            ("Theil–Sen", fit_robust(&cs, &ts)),
        ] {
            let (Some((a, c)), Some(&(_, last))) = (f, sw.cases.last()) else {
                continue;
            };
            // the first parameter value whose constraint count (the builders'
            // formula) predicts more than a minute by the constraints fit
            let at = |v: usize| match sw.param {
                "h" => Case { h: v, ..last },
                _ => Case { r: v, ..last },
            };
            let pred = |v: usize| c * (at(v).predicted_constraints() as f64).powf(a);
            if a > 0.0 && sw.param != "N" {
                if let Some(v) = (2usize..=4096).find(|&v| pred(v) > MAX_PREDICTED_S) {
                    println!(
                        "  by the {how} constraints fit, the first {} over a minute is {} = {v} ({} constraints, {:.0} s predicted)",
                        sw.param,
                        sw.param,
                        at(v).predicted_constraints(),
                        pred(v)
                    );
                }
            }
        }
        if let Some((a, _)) = fit(&xs, &ms) {
            println!("  peak heap ∝ {}^{a:.2}", sw.param);
        }
    }
    println!("\nwhole bench: {:.1} s", t_all.elapsed().as_secs_f64());
}
