"""lpvkit.Controller: replay equivalence against the simulator's trace, the
flag layout against the C header, and the errors."""

import json
import math
import re
import shutil

import numpy as np
import pytest

import lpvkit
from conftest import REPO


def replay(controller, trace):
    n_y, n_ref, n_u = controller.dims
    y = trace.matrix("y", n_y)
    r = trace.matrix("q_ref", n_ref)
    q0 = trace.matrix("q", n_u)[0]
    controller.reset(q0)
    taus, flags = [], []
    for k in range(len(y)):
        taus.append(controller.step(y[k], r[k]))
        flags.append(controller.flags)
    return np.array(taus), flags


def test_replay_from_a_directory_holding_only_controller_json(head_run, tmp_path):
    only = tmp_path / "only"
    only.mkdir()
    shutil.copy(head_run.files["controller"], only / "controller.json")
    c = lpvkit.Controller(only / "controller.json")
    n_y, n_ref, n_u = c.dims
    assert (n_ref, n_u) == (2, 2)
    tau, _ = replay(c, head_run.trace)
    want = head_run.trace.matrix("tau", n_u)
    assert tau.shape == want.shape and len(want) >= 300
    assert np.all(np.isfinite(want))
    rel = np.where(tau == want, 0.0, np.abs(tau - want) / np.maximum(np.abs(want), np.finfo(float).tiny))
    assert rel.max() <= 1e-9, f"largest relative torque difference {rel.max():.3g}"
    # The run moved the head: the comparison is not between zeros.
    assert np.abs(want).max() > 0.1


def test_replay_twice_is_identical_and_reset_restarts(head_run):
    c = lpvkit.Controller(head_run.files["controller"])
    a, fa = replay(c, head_run.trace)
    b, fb = replay(c, head_run.trace)
    assert np.array_equal(a, b) and fa == fb


def test_from_json_matches_from_file(head_run):
    text = open(head_run.files["controller"]).read()
    a, _ = replay(lpvkit.Controller.from_json(text), head_run.trace)
    b, _ = replay(lpvkit.Controller(head_run.files["controller"]), head_run.trace)
    assert np.array_equal(a, b)


def test_step_out_argument_and_lists(head_run):
    c = lpvkit.Controller(head_run.files["controller"])
    n_y, n_ref, n_u = c.dims
    tr = head_run.trace
    y, r = tr.matrix("y", n_y)[0], tr.matrix("q_ref", n_ref)[0]
    c.reset(tr.matrix("q", n_u)[0])
    first = c.step(y, r)
    c.reset(list(tr.matrix("q", n_u)[0]))
    out = np.zeros(n_u)
    got = c.step(list(y), list(r), out=out)
    assert got is out and np.array_equal(out, first)
    assert first.dtype == np.float64 and first.shape == (n_u,)


def test_flags_match_the_c_header():
    header = (REPO / "include" / "lpvkit.h").read_text()
    defines = dict(re.findall(r"^#define LPVKIT_(FLAG_\w+) (.+?)\s*$", header, re.M))
    assert len(defines) == 10, defines
    for name, value in defines.items():
        m = re.fullmatch(r"\((\d+) << (\d+)\)|(\d+)", value)
        assert m, f"LPVKIT_{name} = {value}"
        expected = int(m[1]) << int(m[2]) if m[1] else int(m[3])
        assert getattr(lpvkit, name) == expected, name


def test_bad_measurement_is_flagged_not_raised(head_run):
    c = lpvkit.Controller(head_run.files["controller"])
    n_y, n_ref, n_u = c.dims
    c.reset(np.zeros(n_u))
    tau = c.step(np.full(n_y, np.nan), np.zeros(n_ref))
    assert c.flags & lpvkit.FLAG_FAULT
    assert np.all(np.isfinite(tau))
    tau = c.step(np.zeros(n_y), np.zeros(n_ref))
    assert c.flags & lpvkit.FLAG_RECOVERED
    assert not c.flags & lpvkit.FLAG_FAULT


def test_errors(head_run, tmp_path):
    missing = tmp_path / "nope" / "controller.json"
    with pytest.raises(lpvkit.InputError, match="nope"):
        lpvkit.Controller(missing)
    bad = json.loads(open(head_run.files["controller"]).read())
    del bad["format_version"]
    with pytest.raises(lpvkit.InputError, match="format_version"):
        lpvkit.Controller.from_json(json.dumps(bad))
    with pytest.raises(lpvkit.InputError):
        lpvkit.Controller.from_json("not json")
    c = lpvkit.Controller(head_run.files["controller"])
    n_y, n_ref, n_u = c.dims
    with pytest.raises(lpvkit.Error, match="reset"):
        c.step(np.zeros(n_y), np.zeros(n_ref))
    with pytest.raises(ValueError, match="q0"):
        c.reset(np.zeros(n_u + 1))
    with pytest.raises(ValueError, match=r"q0\[1\]"):
        c.reset([0.0, math.inf])
    c.reset(np.zeros(n_u))
    with pytest.raises(ValueError, match="y has"):
        c.step(np.zeros(n_y + 1), np.zeros(n_ref))
    with pytest.raises(ValueError, match="q_ref has"):
        c.step(np.zeros(n_y), np.zeros(n_ref - 1))
    with pytest.raises(ValueError, match="out has"):
        c.step(np.zeros(n_y), np.zeros(n_ref), out=np.zeros(n_u + 2))
    with pytest.raises(ValueError, match="'y'"):
        c.step("abc", np.zeros(n_ref))


def test_step_with_t_flags_an_off_period_step_and_otherwise_steps_as_step(head_run):
    spec = json.loads(open(head_run.files["controller"]).read())
    ts, tol = spec["plant"]["ts"], spec["timing_tolerance"]
    assert ts > 0 and 0 < tol < 1
    plain = lpvkit.Controller(head_run.files["controller"])
    timed = lpvkit.Controller(head_run.files["controller"])
    n_y, n_ref, n_u = plain.dims
    tr = head_run.trace
    y, r, q0 = tr.matrix("y", n_y), tr.matrix("q_ref", n_ref), tr.matrix("q", n_u)[0]
    plain.reset(q0)
    timed.reset(q0)

    def step(k, t):
        a = plain.step(y[k], r[k])
        b = timed.step(y[k], r[k], t=t)
        # The same step bit for bit; only FLAG_TIMING may differ.
        assert np.array_equal(a, b), k
        assert not plain.flags & lpvkit.FLAG_TIMING
        assert plain.flags == timed.flags & ~lpvkit.FLAG_TIMING, k
        return bool(timed.flags & lpvkit.FLAG_TIMING)

    t = 3.0
    for k in range(100):
        assert not step(k, t), k
        t += ts
    # One period missed: flagged; back on time: not.
    t += ts
    assert step(100, t)
    t += ts
    assert not step(101, t)
    # A repeated or non-finite timestamp is flagged, not raised.
    assert step(102, t)
    assert step(103, math.nan)
    # out= and t= together; t is keyword-only.
    out = np.zeros(n_u)
    plain.step(y[104], r[104])
    assert timed.step(y[104], r[104], out, t=t + ts) is out
    assert not timed.flags & lpvkit.FLAG_TIMING
    with pytest.raises(TypeError):
        timed.step(y[105], r[105], None, t + 2 * ts)
