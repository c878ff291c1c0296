#!/usr/bin/env python3
"""The paper's two TIAGo LMI problems through CVXPY + Clarabel, beside lpvkit.

Builds, with CVXPY, the same LMIs that `lpvkit synth --design
designs/tiago_head.toml` solves, from the same data, and solves them with
Clarabel (the solver lpvkit uses):

* the optimal RUIO, Polya r = 5 over the 4 vertices (Eq. 21: 56 LMIs), the
  decoupling equalities (19b) per vertex (per-vertex E_n, R_n = the tilt
  column of B_n as in the shipped design), the bounds (19c) and the observer
  disc (35); solved as lpvkit solves it: once in the first-guess coordinates
  of lpvkit's `RuioScaling::Auto` (noise-normalised outputs, unmeasured q̇₁
  scaled by its 3 rad/s range), then again in the self-scaled coordinates of
  that solution (c = 1/γ_o, T_i = √(c max_n P_n,ii)); without the second
  solve the first-guess optimum is 35× above the self-scaled one (the
  README's "Numerics"). Its time counts both solves;
* the shifting LQR controller, Polya r = 3 with 4 regions (Eqs. 34a, 34b:
  80 + 80 LMIs) and the bound (32b), with lpvkit's cost scaling
  (`ControllerScaling::Auto`: c = 1/λmax of the averaged plant's Riccati
  solution).

Every strict LMI is imposed with lpvkit's margin ε = 1e-6 (F ≼ −εI). The
vertex matrices, regions and γ's are read from the gains.json that lpvkit
writes; the weights from the design file.

It then prints, from this one run: lpvkit's end-to-end time (`lpvkit synth`:
the four syntheses of the design — RUIO, shifting, fast, slow — each
certified, files written), CVXPY's end-to-end time of its two problems
(modelling + canonicalisation + Clarabel), Clarabel's own time inside CVXPY,
the ratio, and γ_o, γ_c from both tools.

Not part of `cargo test`. Usage (from the repository root):

    python3 -m venv .venv-cmp && .venv-cmp/bin/pip install cvxpy clarabel numpy
    cargo build --release
    .venv-cmp/bin/python benches/compare/cvxpy_tiago.py [--lpvkit target/release/lpvkit] [--runs 3] [--solver auto|schur|clarabel]

Times are wall clock and CPU time (the child's user + system time for
lpvkit, the process's for CVXPY), the minimum over the runs: on a shared
machine CPU time is the steadier figure.
"""

import argparse
import itertools
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter

import clarabel
import cvxpy as cp
import numpy as np

EPS = 1e-6  # lpvkit's default strictness margin (lmi_core::DEFAULT_MARGIN)


def number(v):
    """A design-file quantity: a number, or a string whose first token is one ("3 rad/s")."""
    if isinstance(v, (int, float)):
        return float(v)
    tok = v.split()[0]
    if tok.endswith("%"):
        return float(tok[:-1]) / 100.0
    return float(tok)


def per_joint(v, n):
    return [number(x) for x in v] if isinstance(v, list) else [number(v)] * n


def pair_multiplicities(i):
    """(a, b) -> number of distinct permutations j of i with (j1, j2) = (a, b)."""
    return Counter((j[0], j[1]) for j in set(itertools.permutations(i)))


def polya_pair_sums(r, h, q):
    """For every non-decreasing multi-index of length r over h vertices, Σ_{j ∈ P(i)} q(j1, j2)."""
    cache = {}
    out = []
    for i in itertools.combinations_with_replacement(range(h), r):
        s = 0
        for (a, b), c in sorted(pair_multiplicities(i).items()):
            if (a, b) not in cache:
                cache[(a, b)] = q(a, b)
            s = s + c * cache[(a, b)]
        out.append(s)
    return out


def negdef(m):
    n = m.shape[0]
    return 0.5 * (m + m.T) << -EPS * np.eye(n)


def posdef(m):
    n = m.shape[0]
    return 0.5 * (m + m.T) >> EPS * np.eye(n)


def disc_lmi(y, z, sigma, rho):
    """[[−ρY, Z − σY], [*, −ρY]] (lmi-core's Region::Disc, centre +σ)."""
    return cp.bmat([[-rho * y, z - sigma * y], [(z - sigma * y).T, -rho * y]])


def dare(a, b, q, r, iters=2000):
    p = q.copy()
    for _ in range(iters):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        pn = a.T @ p @ a - a.T @ p @ b @ k + q
        if np.max(np.abs(pn - p)) <= 1e-14 * np.max(np.abs(pn)):
            return pn
        p = pn
    return p


def ruio_problem(g, design, r=5, scale=None):
    a = [np.array(m) for m in g["plant"]["a"]]
    b = [np.array(m) for m in g["plant"]["b"]]
    c = np.array(g["plant"]["c"])
    h, nx, ny = len(a), a[0].shape[0], c.shape[0]
    n = nx // 2
    obs = design["observer"]
    r_o = np.diag([number(v) for v in obs["r_o"]])
    sq = per_joint(obs["process_noise_qd"], n) + per_joint(obs["process_noise_q"], n)
    q_o = np.diag(np.square(sq))
    disc = g["observer"]["region"]
    # RuioScaling::Auto, first guess: D = √R_o; a state measured by a selector
    # row of C gets T_i = D_j, the unmeasured q̇₁ its range (3 rad/s).
    d = np.sqrt(np.diag(r_o))
    rng = [max(abs(lo), abs(hi)) for lo, hi in zip(g_state_min(design, n), g_state_max(design, n))]
    t = np.zeros(nx)
    for i in range(nx):
        sel = [j for j in range(ny) if c[j, i] != 0 and all(c[j, k] == 0 for k in range(nx) if k != i)]
        t[i] = d[sel[0]] / abs(c[sel[0], i]) if sel else rng[i]
    cost = 1.0
    if scale is not None:  # self-scaled coordinates from a previous solution
        cost, t, d = scale
    tm, ti, di = np.diag(t), np.diag(1 / t), np.diag(1 / d)
    a_s = [ti @ m @ tm for m in a]
    b_s = []
    for m in b:
        bs = ti @ m
        bs = bs / np.where(np.linalg.norm(bs, axis=0) > 0, np.linalg.norm(bs, axis=0), 1.0)
        b_s.append(bs)
    unknown = [j for j in range(n) if np.any(c[:, j] != 0)]  # "measured_velocity"
    c_s = di @ c @ tm
    q_s = cost * (ti @ q_o @ ti)
    r_s = cost * (di @ r_o @ di)
    h_s = np.diag(np.sqrt(np.diag(q_s)))
    r_inv = np.linalg.inv(r_s)

    x = [cp.Variable((nx, nx), symmetric=True) for _ in range(h)]
    s = [cp.Variable((nx, ny)) for _ in range(h)]
    w = [cp.Variable((nx, ny)) for _ in range(h)]
    gamma = cp.Variable()
    xn = [x[k] @ a_s[k] + s[k] @ (c_s @ a_s[k]) - w[k] @ c_s for k in range(h)]
    zx, zy = np.zeros((nx, nx)), np.zeros((nx, ny))

    def q(j1, j2):
        return cp.bmat(
            [
                [-x[j1], xn[j1], x[j1] @ h_s.T, w[j1]],
                [xn[j1].T, -x[j2], zx, zy],
                [(x[j1] @ h_s.T).T, zx, -np.eye(nx), zy],
                [w[j1].T, zy.T, zy.T, -r_inv],
            ]
        )

    cons = [negdef(m) for m in polya_pair_sums(r, h, q)]
    for k in range(h):
        cons.append((x[k] + s[k] @ c_s) @ b_s[k][:, unknown] == 0)  # (19b)
        cons.append(posdef(cp.bmat([[gamma * np.eye(nx), tm], [tm, x[k]]])))  # (19c)
        cons.append(negdef(disc_lmi(x[k], xn[k], disc["sigma"], disc["rho"])))  # (35)
    d0 = d / np.sqrt(cost)

    def next_scale():
        """lpvkit's self-scaling: c = 1/γ_o, T_i = √(c max_n P_n,ii), D = √c D⁰ (P_n = X_n⁻¹, original coordinates)."""
        g_o = gamma.value / cost
        c_new = 1.0 / g_o
        p_max = np.zeros(nx)
        for k in range(h):
            x_orig = ti @ x[k].value @ ti * cost
            p_max = np.maximum(p_max, np.diag(np.linalg.inv(x_orig)))
        return c_new, np.sqrt(p_max * c_new), d0 * np.sqrt(c_new)

    return cp.Problem(cp.Minimize(gamma), cons), gamma, cost, next_scale


def ruio_self_scaled(g, design):
    """The RUIO as lpvkit solves it: a first solve in the first-guess coordinates,
    then the same Polya problem in the self-scaled coordinates of that solution."""
    prob, gamma, cost, next_scale = ruio_problem(g, design)
    prob.solve(solver=cp.CLARABEL)
    first = (prob.solver_stats.solve_time, prob.solver_stats.num_iters)
    prob2, gamma2, cost2, _ = ruio_problem(g, design, scale=next_scale())
    return prob2, gamma2, cost2, first


def g_state_min(design, n):
    m = design["model"]
    return [-v for v in per_joint(m["qd_max"], n)] + per_joint(m["q_min"], n)


def g_state_max(design, n):
    m = design["model"]
    return per_joint(m["qd_max"], n) + per_joint(m["q_max"], n)


def deg_or_rad(v):
    return np.deg2rad(number(v)) if isinstance(v, str) and "deg" in v else number(v)


def controller_problem(g, design, r=3):
    a = [np.array(m) for m in g["plant"]["a"]]
    b = [np.array(m) for m in g["plant"]["b"]]
    h, nx, nu = len(a), a[0].shape[0], b[0].shape[1]
    ctl = design["controller"]
    q_c = np.diag(np.array(per_joint(ctl["delta_q"], nx)) / np.square(per_joint(ctl["d_q"], nx)))
    r_c = np.diag(np.array(per_joint(ctl["delta_r"], nu)) / np.square(per_joint(ctl["d_r"], nu)))
    regions = g["controller"]["regions"]
    p_star = dare(sum(a) / h, sum(b) / h, q_c, r_c)
    cost = 1.0 / np.max(np.linalg.eigvalsh(p_star))
    h_c = np.diag(np.sqrt(np.diag(q_c) * cost))
    r_inv = np.linalg.inv(r_c * cost)

    y = cp.Variable((nx, nx), symmetric=True)
    w = [[cp.Variable((nu, nx)) for _ in regions] for _ in range(h)]
    gamma = cp.Variable()
    zx, zu = np.zeros((nx, nx)), np.zeros((nx, nu))
    cons = [posdef(cp.bmat([[gamma * np.eye(nx), np.eye(nx)], [np.eye(nx), y]]))]  # (32b)
    for k, reg in enumerate(regions):

        def main(j1, j2, k=k):
            off = y @ a[j1].T - w[j1][k].T @ b[j2].T
            return cp.bmat(
                [
                    [-y, off, y @ h_c.T, w[j1][k].T],
                    [off.T, -y, zx, zu],
                    [(y @ h_c.T).T, zx, -np.eye(nx), zu],
                    [w[j1][k], zu.T, zu.T, -r_inv],
                ]
            )

        def pole(j1, j2, k=k, reg=reg):
            z = a[j1] @ y - b[j2] @ w[j1][k]
            return disc_lmi(y, z, reg["sigma"], reg["rho"])

        cons += [negdef(m) for m in polya_pair_sums(r, h, main)]  # (34a)
        cons += [negdef(m) for m in polya_pair_sums(r, h, pole)]  # (34b)
    return cp.Problem(cp.Minimize(gamma), cons), gamma, cost, None


def cvxpy_run(build, g, design):
    w0, c0 = time.perf_counter(), time.process_time()
    prob, gamma, cost, first = build(g, design)
    w1, c1 = time.perf_counter(), time.process_time()
    prob.solve(solver=cp.CLARABEL)
    w2, c2 = time.perf_counter(), time.process_time()
    if prob.status not in ("optimal", "optimal_inaccurate"):
        sys.exit(f"CVXPY: {build.__name__} {prob.status}")
    extra_t, extra_it = first if isinstance(first, tuple) else (0.0, 0)
    return {
        "gamma": gamma.value / cost,
        "build_wall": w1 - w0,
        "build_cpu": c1 - c0,
        "wall": w2 - w0,
        "cpu": c2 - c0,
        "clarabel": prob.solver_stats.solve_time + extra_t,
        "iterations": prob.solver_stats.num_iters + extra_it,
        "constraints": len(prob.constraints),
    }


def lpvkit_run(exe, design_path, out, solver):
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    p = subprocess.run(
        [exe, "synth", "--design", design_path, "--out", out, "--solver", solver],
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - w0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(f"lpvkit synth failed ({p.returncode}):\n{p.stderr}")
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    lines = [l for l in p.stderr.splitlines() if l.startswith("synth: ")]
    return wall, cpu, lines


def main():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lpvkit", default=os.path.join(root, "target", "release", "lpvkit"))
    ap.add_argument("--design", default=os.path.join(root, "designs", "tiago_head.toml"))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument(
        "--solver",
        default="auto",
        choices=["auto", "schur", "clarabel"],
        help="lpvkit synth's --solver (lmi-core's backend, default auto as lpvkit's; CVXPY always uses Clarabel)",
    )
    args = ap.parse_args()
    with open(args.design, "rb") as f:
        design = tomllib.load(f)

    with tempfile.TemporaryDirectory() as tmp:
        ours = [lpvkit_run(args.lpvkit, args.design, tmp, args.solver) for _ in range(args.runs)]
        with open(os.path.join(tmp, "gains.json")) as f:
            g = json.load(f)
    theirs = {
        "ruio": [cvxpy_run(ruio_self_scaled, g, design) for _ in range(args.runs)],
        "shifting": [cvxpy_run(controller_problem, g, design) for _ in range(args.runs)],
    }

    lw = min(o[0] for o in ours)
    lc = min(o[1] for o in ours)
    print(f"cvxpy {cp.__version__}, clarabel {clarabel.__version__}, numpy {np.__version__}; best of {args.runs} runs")
    print(
        f"lpvkit synth --solver {args.solver} (4 syntheses, certified, files written): "
        f"{lw:.3f} s wall, {lc:.3f} s CPU"
    )
    for l in ours[-1][2]:
        print(f"  {l}")
    tot_w = tot_c = 0.0
    ref = {"ruio": g["observer"]["gamma"], "shifting": g["controller"]["gamma"]}
    for name, runs in theirs.items():
        bw = min(r["wall"] for r in runs)
        bc = min(r["cpu"] for r in runs)
        tot_w += bw
        tot_c += bc
        r = runs[-1]
        rel = abs(r["gamma"] - ref[name]) / abs(ref[name])
        print(
            f"CVXPY + Clarabel, {name}: {bw:.3f} s wall, {bc:.3f} s CPU "
            f"(modelling {min(x['build_wall'] for x in runs):.3f} s, Clarabel's own "
            f"{min(x['clarabel'] for x in runs):.3f} s, {r['iterations']} iterations, "
            f"{r['constraints']} constraints); γ = {r['gamma']:.6e}, lpvkit {ref[name]:.6e} "
            f"(relative difference {rel:.1e})"
        )
    print(f"CVXPY + Clarabel, both problems: {tot_w:.3f} s wall, {tot_c:.3f} s CPU")
    print(f"ratio CVXPY ÷ lpvkit: {tot_w / lw:.1f}× wall, {tot_c / lc:.1f}× CPU")


if __name__ == "__main__":
    main()
