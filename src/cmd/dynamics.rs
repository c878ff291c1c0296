//! `lpvkit dynamics`: the terms of Eq. (1) for a URDF at given states.

use crate::error::CliError;
use clap::Args as ClapArgs;
use robot_urdf::nalgebra::{DMatrix, Vector3};
use robot_urdf::Data;
use serde_json::{json, Value};
use std::io::Write as _;
use std::path::PathBuf;

/// Arguments of `lpvkit dynamics`.
#[derive(ClapArgs, Debug)]
#[command(
    after_help = "Prints JSON {\"joints\": [names], \"b_pairs\": [[j, k], ...], \"states\": [{\"q\", \"qd\", \"qdd\", \
    \"tau\", \"M\", \"G\", \"nle\", \"coriolis_matrix\", \"B\", \"C\"}]}: tau = M qdd + B[qd qd] + C[qd^2] + G \
    (Eq. 1), nle = n(q, qd) including gravity, coriolis_matrix = the Christoffel C(q, qd) with \
    C(q, qd) qd = nle - G; matrices as arrays of rows; B's columns are the pairs j < k of b_pairs \
    (0-based). SI units: rad, rad/s, rad/s^2, N m.\n\nExample:\n  lpvkit dynamics --urdf models/tiago_head.urdf --q 0.1,-0.2 --qd 0.3,0"
)]
pub struct Args {
    /// The URDF chain.
    #[command(flatten)]
    pub chain: super::ChainArgs,
    /// A JSON file with an array of states {"q": [...], "qd": [...], "qdd": [...]}
    /// (qd and qdd default to zeros).
    #[arg(long, conflicts_with_all = ["q", "qd", "qdd"])]
    pub states: Option<PathBuf>,
    /// Gravity in the base frame, m/s², as x,y,z (default 0,0,-9.81).
    #[arg(long, allow_hyphen_values = true)]
    pub gravity: Option<String>,
    /// One state: joint positions, rad, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Joint velocities, rad/s, comma-separated (default zeros).
    #[arg(long, allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint accelerations, rad/s², comma-separated (default zeros).
    #[arg(long, allow_hyphen_values = true)]
    pub qdd: Option<String>,
}

fn parse_list(flag: &str, s: &str) -> Result<Vec<f64>, CliError> {
    s.split(',')
        .map(|t| {
            let t = t.trim();
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    CliError::input(format!("--{flag}: '{t}' is not a finite number (in '{s}')"))
                })
        })
        .collect()
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::from((0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<f64>>()))
            .collect(),
    )
}

/// One state of the input: (q, qd, qdd).
type State = (Vec<f64>, Vec<f64>, Vec<f64>);

fn read_states(path: &PathBuf, n: usize) -> Result<Vec<State>, CliError> {
    let name = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::input(format!("cannot read states file '{name}': {e}")))?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| CliError::input(format!("states file '{name}' is not valid JSON: {e}")))?;
    let arr = v.as_array().ok_or_else(|| {
        CliError::input(format!(
            "states file '{name}': expected a JSON array of states"
        ))
    })?;
    let mut out = Vec::with_capacity(arr.len());
    for (k, s) in arr.iter().enumerate() {
        let obj = s.as_object().ok_or_else(|| {
            CliError::input(format!("states file '{name}': state {k} is not an object"))
        })?;
        for key in obj.keys() {
            if !matches!(key.as_str(), "q" | "qd" | "qdd") {
                return Err(CliError::input(format!(
                    "states file '{name}': state {k} has unknown key \"{key}\" (expected q, qd, qdd)"
                )));
            }
        }
        let get = |key: &str, required: bool| -> Result<Vec<f64>, CliError> {
            match obj.get(key) {
                None if !required => Ok(vec![0.0; n]),
                None => Err(CliError::input(format!(
                    "states file '{name}': state {k} has no \"{key}\""
                ))),
                Some(x) => {
                    let a = x.as_array().ok_or_else(|| {
                        CliError::input(format!(
                            "states file '{name}': state {k} \"{key}\" is not an array"
                        ))
                    })?;
                    let vals: Option<Vec<f64>> = a.iter().map(|e| e.as_f64()).collect();
                    let vals = vals.ok_or_else(|| {
                        CliError::input(format!(
                            "states file '{name}': state {k} \"{key}\" has a non-number"
                        ))
                    })?;
                    if vals.len() != n {
                        return Err(CliError::input(format!(
                            "states file '{name}': state {k} \"{key}\" has {} values, the chain has {n} joints",
                            vals.len()
                        )));
                    }
                    Ok(vals)
                }
            }
        };
        out.push((get("q", true)?, get("qd", false)?, get("qdd", false)?));
    }
    Ok(out)
}

/// Runs `lpvkit dynamics`.
pub fn run(args: Args) -> Result<(), CliError> {
    let mut model = args
        .chain
        .load()
        .map_err(|e| CliError::input(e.to_string()))?;
    let n = model.nv();
    if let Some(g) = &args.gravity {
        let v = parse_list("gravity", g)?;
        if v.len() != 3 {
            return Err(CliError::input(format!(
                "--gravity: expected x,y,z, got {} values in '{g}'",
                v.len()
            )));
        }
        model.set_gravity(Vector3::new(v[0], v[1], v[2]));
    }
    let states: Vec<State> = match &args.states {
        Some(path) => read_states(path, n)?,
        None => {
            let q = args.q.as_deref().ok_or_else(|| {
                CliError::input("give --states FILE or --q (with optional --qd, --qdd)")
            })?;
            let one = |flag: &str, s: Option<&str>| -> Result<Vec<f64>, CliError> {
                match s {
                    None => Ok(vec![0.0; n]),
                    Some(s) => {
                        let v = parse_list(flag, s)?;
                        if v.len() != n {
                            return Err(CliError::input(format!(
                                "--{flag}: {} values given, the chain has {n} joints ({})",
                                v.len(),
                                model.joint_names().join(", ")
                            )));
                        }
                        Ok(v)
                    }
                }
            };
            vec![(
                one("q", Some(q))?,
                one("qd", args.qd.as_deref())?,
                one("qdd", args.qdd.as_deref())?,
            )]
        }
    };

    let mut data = Data::new(&model);
    let dyn_err = |e: robot_urdf::Error| CliError::input(e.to_string());
    let mut out_states = Vec::with_capacity(states.len());
    for (q, qd, qdd) in &states {
        let tau = robot_urdf::rnea(&model, &mut data, q, qd, qdd)
            .map_err(dyn_err)?
            .as_slice()
            .to_vec();
        let m = rows(robot_urdf::crba(&model, &mut data, q).map_err(dyn_err)?);
        let g = robot_urdf::gravity(&model, &mut data, q)
            .map_err(dyn_err)?
            .as_slice()
            .to_vec();
        let nle = robot_urdf::nonlinear_effects(&model, &mut data, q, qd)
            .map_err(dyn_err)?
            .as_slice()
            .to_vec();
        let cm = rows(robot_urdf::coriolis_matrix(&model, &mut data, q, qd).map_err(dyn_err)?);
        let (b, c) = robot_urdf::coriolis_centrifugal(&model, &mut data, q).map_err(dyn_err)?;
        out_states.push(json!({
            "q": q, "qd": qd, "qdd": qdd,
            "tau": tau, "M": m, "G": g, "nle": nle,
            "coriolis_matrix": cm, "B": rows(b), "C": rows(c),
        }));
    }
    let pairs: Vec<[usize; 2]> = (0..n)
        .flat_map(|j| (j + 1..n).map(move |k| [j, k]))
        .collect();
    let doc = json!({
        "urdf": args.chain.urdf.display().to_string(),
        "joints": model.joint_names(),
        "gravity": model.gravity().as_slice(),
        "b_pairs": pairs,
        "states": out_states,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| CliError::other(e.to_string()))?;
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{text}")
        .map_err(|e| CliError::other(format!("cannot write the output: {e}")))?;
    Ok(())
}
