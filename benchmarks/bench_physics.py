"""Physics benchmarks of tether-gym: right-hand side, long propagation, batch stepping.

Run as::

    python benchmarks/bench_physics.py            # full (includes the rtol 1e-13 reference)
    python benchmarks/bench_physics.py --quick    # < 30 s, skips the rtol 1e-13 reference
    python benchmarks/bench_physics.py --json out.json

Everything is measured in one run and reported as times and ratios; nothing
here asserts on a time.  The goals are printed next to the measurements.

1. Cost of one evaluation of the corrected equations for N = 2:
   (a) :func:`tether_gym.physics.eom.formation_rhs` called M times from a
       compiled loop (the kernel itself), (b) the same kernel called once per
       call from Python (dispatch overhead included), (c)
       :func:`~tether_gym.physics.eom.formation_rhs_batch` over 1024
       formations, per formation, (d) :func:`rhs_numpy`, a plain-numpy
       transcription of ``_rhs_corrected`` vectorised over a batch, single
       call and 1024 formations (checked equal to the kernel).
2. The 446-day exponential retrieval of Sec. IV.C (500 m -> 50 m,
   lambda_e = -0.3, spin 30 n -> ~3000 n, southern Genesis halo) to the law's
   switch time, :func:`propagate_fast` at its defaults against
   :func:`propagate_reference` at rtol 1e-10 / atol 1e-12 and at
   rtol 1e-13 / atol 1e-15.
3. the batch layer, ``envs.core.FormationBatch.step``, over one 0.25-day interval for 1, 16,
   256 formations (200 m tethers, spin 10 n): the environment's step.

Only ``--json PATH`` writes to disk.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import numba
import numpy as np
from numba import njit

from tether_gym.physics import eom, integrate, laws, units

# the plain-numpy equations live in the tests, as the reference they are
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))
from tests.physics.numpy_reference import (  # noqa: E402
    GENESIS_SOUTH,
    kernel_batch,
    match_errors,
    random_formations,
    rhs_numpy,
)

# ----------------------------------------------------------------------------
# Set-up shared with tests/physics/test_integrate.py
# ----------------------------------------------------------------------------

#: Mass ratios of the two-subsatellite formation of Sec. IV.
MU = np.array([1 / 3, 1 / 3])

GOAL_RHS_SINGLE_US = 1.0
GOAL_RHS_BATCH_US = 0.5
GOAL_SPEEDUP = 5.0
GOAL_SPIN_REL = 1e-6
GOAL_PHI_DEG = 1e-4
GOAL_NUMPY_MATCH = 1e-12


def formation_state(spin=10.0, phi_deg=(85.0, 95.0), orbit=GENESIS_SOUTH):
    """Two tethers at theta = 0, pi spinning at ``spin`` (units of n) on the halo."""
    x0, z0, vy0 = orbit
    q = np.array([x0, 0.0, z0, 0.0, np.pi, np.radians(phi_deg[0]), np.radians(phi_deg[1])])
    qd = np.array([0.0, vy0, 0.0, spin, spin, 0.0, 0.0])
    return eom.pack_state(q, qd)


def retrieval_case():
    """(y0, law, t_end) of the exponential retrieval 500 m -> 50 m, lambda_e = -0.3."""
    l0 = np.full(2, units.m_to_nd(500.0))
    law = laws.ExponentialLaw(l0, -0.3, l0 / 10)
    return formation_state(spin=30.0), law, float(law.switch_times()[-1])


def compare_numpy_to_kernel(ys, ls, lds, ldds, mus, fps, fsubs):
    """Differences between :func:`rhs_numpy` and the compiled kernel.

    Returns a dict: ``abs_dy`` the max absolute difference of dy, ``rel_dy``
    the max over formations and 3-vector blocks of dy (R', R'', u_i', u_i'')
    of |diff|_inf / |dy_block|_inf, ``rel_tension`` the max over formations
    of |diff|_inf / |tension|_inf (norm-wise: a tether's tension carries the
    round-off of the other tethers' terms through the parent's recoil, so a
    light tether next to a 1e9 times stiffer one cannot match element-wise),
    ``rel_tension_elementwise`` the max of |diff| / |tension| (for
    information), ``n_bad_status`` kernel failures.
    """
    dy_k, t_k, status = kernel_batch(ys, ls, lds, ldds, mus, fps, fsubs)
    dy_n, t_n = rhs_numpy(ys, ls, lds, ldds, mus, fps, fsubs)
    return match_errors(dy_n, t_n, dy_k, t_k) | {"n_bad_status": int(np.count_nonzero(status))}


# ----------------------------------------------------------------------------
# 1. Right-hand side
# ----------------------------------------------------------------------------


@njit(cache=False)  # not cached: the benchmark writes nothing to disk
def _kernel_loop(y, l, ld, ldd, mu, fp, fsub, model, dy, tens, m):
    """Call formation_rhs m times; each call depends on the previous one (as DOP853 stages do)."""
    y1 = y[1]
    acc = 0.0
    for _ in range(m):
        eom.formation_rhs(y, l, ld, ldd, mu, fp, fsub, model, dy, tens)
        acc += dy[3]
        # a data dependence on the previous call that leaves y unchanged (numba
        # compiles without fast-math, so 0.0 * x is not folded away)
        y[1] = y1 + 0.0 * dy[4]
    y[1] = y1
    return acc


def _best(fn, number, repeats):
    """Best of ``repeats`` wall times of ``number`` calls of fn, per call [s]."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def bench_rhs(quick: bool) -> dict:
    nb = 1024
    rep = 3 if quick else 7
    y0, law, _ = retrieval_case()
    l, ld, ldd = law.evaluate(0.0)
    fp = np.zeros(3)
    fsub = np.zeros((2, 3))
    dy = np.empty_like(y0)
    tens = np.empty(2)
    model = eom.MODEL_CORRECTED
    y = y0.copy()

    # warm up every compiled function outside the timings
    m = 200_000 if quick else 1_000_000
    _kernel_loop(y, l, ld, ldd, MU, fp, fsub, model, dy, tens, 10)
    eom.formation_rhs(y, l, ld, ldd, MU, fp, fsub, model, dy, tens)

    def loop():
        _kernel_loop(y, l, ld, ldd, MU, fp, fsub, model, dy, tens, m)

    t_loop = _best(loop, 1, rep) / m

    def single():
        eom.formation_rhs(y, l, ld, ldd, MU, fp, fsub, model, dy, tens)

    t_py = _best(single, 20_000 if quick else 100_000, rep)

    # batches: the same state repeated, and random states for the equality check
    ys = np.repeat(y0[None], nb, 0)
    bl, bld, bldd = (np.repeat(v[None], nb, 0) for v in (l, ld, ldd))
    bmu = np.repeat(MU[None], nb, 0)
    bfp = np.zeros((nb, 3))
    bfsub = np.zeros((nb, 2, 3))
    dys = np.empty_like(ys)
    btens = np.empty((nb, 2))
    eom.formation_rhs_batch(ys, bl, bld, bldd, bmu, bfp, bfsub, model, dys, btens)

    def batch():
        eom.formation_rhs_batch(ys, bl, bld, bldd, bmu, bfp, bfsub, model, dys, btens)

    t_batch = _best(batch, 100 if quick else 500, rep) / nb

    one = tuple(v[:1] for v in (ys, bl, bld, bldd, bmu, bfp, bfsub))

    def np_single():
        rhs_numpy(*one)

    t_np1 = _best(np_single, 500 if quick else 2000, rep)

    def np_batch():
        rhs_numpy(ys, bl, bld, bldd, bmu, bfp, bfsub)

    t_npb = _best(np_batch, 20 if quick else 100, rep) / nb

    # equality of the numpy transcription and the kernel
    fixed = compare_numpy_to_kernel(*one)
    rng = np.random.default_rng(12345)
    rand = compare_numpy_to_kernel(*random_formations(rng, nb, 2))
    return {
        "kernel_loop_us": t_loop * 1e6,
        "kernel_python_us": t_py * 1e6,
        "kernel_batch_us": t_batch * 1e6,
        "numpy_single_us": t_np1 * 1e6,
        "numpy_batch_us": t_npb * 1e6,
        "loop_calls": m,
        "match_fixed": fixed,
        "match_random_n2": rand,
    }


def print_rhs(r: dict) -> None:
    a, b, c = r["kernel_loop_us"], r["kernel_python_us"], r["kernel_batch_us"]
    d1, db = r["numpy_single_us"], r["numpy_batch_us"]
    print("\n1. Right-hand side, N = 2 (corrected equations), best-of wall time per call")
    print(f"   {'variant':<52}{'us/call':>10}  goal")
    print(f"   {'(a) kernel in a compiled loop':<52}{a:>10.3f}  <= {GOAL_RHS_SINGLE_US} us "
          f"({_ok(a <= GOAL_RHS_SINGLE_US)})")
    print(f"   {'(b) kernel called from Python, once per call':<52}{b:>10.3f}  "
          f"(dispatch overhead {b - a:.2f} us)")
    print(f"   {'(c) formation_rhs_batch, 1024 formations, per formation':<52}{c:>10.3f}  "
          f"<= {GOAL_RHS_BATCH_US} us ({_ok(c <= GOAL_RHS_BATCH_US)})")
    print(f"   {'(d) numpy, single call (B = 1)':<52}{d1:>10.3f}")
    print(f"   {'(d) numpy, 1024 formations, per formation':<52}{db:>10.3f}")
    print(f"   ratios numpy/compiled: single {d1 / a:.0f}x vs (a), {d1 / b:.1f}x vs (b); "
          f"batched {db / c:.1f}x vs (c)")
    for key, label in (("match_fixed", "retrieval state"),
                       ("match_random_n2", "1024 random states")):
        m = r[key]
        print(f"   numpy vs kernel on the {label}: max |d dy| = {m['abs_dy']:.2e}, "
              f"max rel (per 3-vector) = {m['rel_dy']:.2e}, tension rel = "
              f"{m['rel_tension']:.2e} (<= {GOAL_NUMPY_MATCH:g}: "
              f"{_ok(max(m['rel_dy'], m['rel_tension']) <= GOAL_NUMPY_MATCH)}; "
              f"element-wise {m['rel_tension_elementwise']:.1e})")


# ----------------------------------------------------------------------------
# 2. The 446-day exponential retrieval
# ----------------------------------------------------------------------------


def _final_errors(tr, ref) -> dict:
    q, qd = tr.angles()
    qr, qdr = ref.angles()
    n = MU.size
    dth = np.angle(np.exp(1j * (q[-1, 3 : 3 + n] - qr[-1, 3 : 3 + n])))
    return {
        "spin_rel": np.abs(qd[-1, 3 : 3 + n] / qdr[-1, 3 : 3 + n] - 1.0).tolist(),
        "phi_deg": np.abs(np.degrees(q[-1, 3 + n :] - qr[-1, 3 + n :])).tolist(),
        "theta_deg": np.abs(np.degrees(dth)).tolist(),
    }


def _fast_counts(y0, law, t_end) -> tuple[int, int]:
    """Accepted and rejected steps of the fast propagator (same calls as propagate_fast)."""
    y = y0.copy()
    fp = np.zeros(3)
    fsub = np.zeros((2, 3))
    tmin = np.empty(2)
    tend = np.empty(2)
    h = -1.0
    acc = rej = 0
    for ta, tb, seg in law.pieces(0.0, t_end):
        h, ns, nr, st = integrate.dop853_interval(
            y, ta, tb, seg, MU, fp, fsub, eom.MODEL_CORRECTED, integrate.DEFAULT_RTOL,
            integrate.DEFAULT_ATOL, h, 50_000_000, True, tmin, tend, integrate.NO_GEOMETRY,
        )
        if st != 0:
            raise FloatingPointError(f"fast propagator failed with status {st}")
        acc += ns
        rej += nr
    return acc, rej


def bench_retrieval(quick: bool) -> dict:
    y0, law, t_end = retrieval_case()
    # warm-up (JIT / cache load) outside the timings
    integrate.propagate_fast(y0, (0.0, 0.01), law, MU)
    integrate.propagate_reference(y0, (0.0, 0.001), law, MU, rtol=1e-10, atol=1e-12,
                                  detect_slack=False)
    _fast_counts(formation_state(spin=30.0), laws.ConstantLength(np.full(2, 1e-7)), 1e-3)

    out = {"t_end_tau": t_end, "t_end_days": units.tau_to_days(t_end)}
    fast = integrate.propagate_fast(y0, (0.0, t_end), law, MU)
    acc, rej = _fast_counts(y0, law, t_end)
    _, qd = fast.angles()
    out["fast"] = {
        "cpu_s": fast.cpu_s, "steps": fast.n_steps, "rejected": rej,
        "rhs_calls": 13 * acc + 12 * rej + 1, "spin_end": qd[-1, 3:5].tolist(),
        "rtol": integrate.DEFAULT_RTOL, "atol": integrate.DEFAULT_ATOL,
    }
    assert acc == fast.n_steps
    refs = {"ref_1e-10": (1e-10, 1e-12)}
    if not quick:
        refs["ref_1e-13"] = (1e-13, 1e-15)
    trs = {}
    for name, (rtol, atol) in refs.items():
        tr = integrate.propagate_reference(y0, (0.0, t_end), law, MU, rtol=rtol, atol=atol,
                                           detect_slack=False)
        trs[name] = tr
        _, qdr = tr.angles()
        out[name] = {
            "cpu_s": tr.cpu_s, "rhs_calls": tr.n_steps, "steps_approx": tr.n_steps // 12,
            "rtol": rtol, "atol": atol, "spin_end": qdr[-1, 3:5].tolist(),
            "speedup_fast": tr.cpu_s / fast.cpu_s,
            "fast_error": _final_errors(fast, tr),
        }
    if "ref_1e-13" in trs:
        out["ref_1e-13"]["ref_1e-10_error"] = _final_errors(trs["ref_1e-10"], trs["ref_1e-13"])
    return out


def print_retrieval(r: dict) -> None:
    f = r["fast"]
    print(f"\n2. Exponential retrieval 500 m -> 50 m, lambda_e = -0.3, spin 30 n, to the switch "
          f"(tau = {r['t_end_tau']:.4f}, {r['t_end_days']:.1f} days)")
    print(f"   spin at the end (theta' of both tethers, units of n): "
          f"{f['spin_end'][0]:.3f}, {f['spin_end'][1]:.3f}")
    print(f"   {'propagator':<34}{'CPU s':>9}{'steps':>10}{'RHS calls':>11}{'speedup':>9}")
    print(f"   {'fast (rtol 1e-12, atol 1e-14)':<34}{f['cpu_s']:>9.3f}{f['steps']:>10d}"
          f"{f['rhs_calls']:>11d}{'':>9}   ({f['rejected']} rejected)")
    for name in ("ref_1e-10", "ref_1e-13"):
        if name not in r:
            continue
        g = r[name]
        label = f"scipy DOP853 (rtol {g['rtol']:g}, atol {g['atol']:g})"
        print(f"   {label:<34}{g['cpu_s']:>9.3f}{'~' + str(g['steps_approx']):>10}"
              f"{g['rhs_calls']:>11d}{g['speedup_fast']:>8.1f}x")
    for name in ("ref_1e-10", "ref_1e-13"):
        if name not in r:
            continue
        e = r[name]["fast_error"]
        print(f"   fast vs {name}: theta' rel {_pair(e['spin_rel'])}, "
              f"phi {_pair(e['phi_deg'])} deg, theta {_pair(e['theta_deg'])} deg")
    if "ref_1e-13" in r:
        e = r["ref_1e-13"]["ref_1e-10_error"]
        print(f"   ref_1e-10 vs ref_1e-13: theta' rel {_pair(e['spin_rel'])}, "
              f"phi {_pair(e['phi_deg'])} deg, theta {_pair(e['theta_deg'])} deg")
    g = r["ref_1e-10"]
    e = g["fast_error"]
    print(f"   goal: >= {GOAL_SPEEDUP:g}x faster than ref_1e-10 ({_ok(g['speedup_fast'] >= 5)}), "
          f"theta' within {GOAL_SPIN_REL:g} rel ({_ok(max(e['spin_rel']) <= GOAL_SPIN_REL)}), "
          f"phi within {GOAL_PHI_DEG:g} deg ({_ok(max(e['phi_deg']) <= GOAL_PHI_DEG)})")


# ----------------------------------------------------------------------------
# 3. the batch layer (envs.core.FormationBatch)
# ----------------------------------------------------------------------------


def bench_advance(quick: bool) -> dict:
    """The one batch layer, ``envs.core.FormationBatch.step``, over 0.25-day intervals with
    zero actions (HaloStationkeeping: 200 m tethers, spin 10 n), with all numba threads and
    with one thread."""
    from tether_gym.envs import core, load_scenario

    cfg = load_scenario("halo_stationkeeping", control_interval_days=0.25)
    n_int = 10 if quick else 40
    threads_all = numba.get_num_threads()
    out = {"interval_days": 0.25, "threads": threads_all, "load_avg_1min": _load()}
    rows = []
    try:
        for threads in dict.fromkeys((threads_all, 1)):
            numba.set_num_threads(threads)
            for nb in (1, 16, 256):
                batch = core.FormationBatch(cfg, nb)  # threads from B >= 64, as the env
                rng = np.random.default_rng(7)
                for b in range(nb):
                    batch.reset_member(b, rng)
                actions = np.zeros((nb, cfg.n_tethers + 3))
                batch.step(actions)  # warm-up (and a realistic step estimate)
                times = []
                for _ in range(n_int):
                    c0 = time.perf_counter()
                    batch.step(actions)
                    times.append(time.perf_counter() - c0)
                    if np.any(batch.reason == core.REASON_NUMERICAL):
                        raise FloatingPointError("FormationBatch.step: a numerical failure")
                wall = float(np.median(times))
                rows.append({
                    "threads": threads,
                    "n_formations": nb,
                    "wall_ms_per_call": wall * 1e3,
                    "wall_ms_per_call_min": float(np.min(times)) * 1e3,
                    "wall_ms_per_call_max": float(np.max(times)) * 1e3,
                    "intervals_per_s_per_formation": 1.0 / wall,
                    "formation_intervals_per_s": nb / wall,
                })
    finally:
        numba.set_num_threads(threads_all)
    out["rows"] = rows
    out["load_avg_1min_after"] = _load()
    return out


def print_advance(r: dict) -> None:
    print(f"\n3. envs.core.FormationBatch.step over {r['interval_days']} day, 200 m tethers, "
          f"spin 10 n, zero actions; median wall per call over successive intervals (load "
          f"average {r['load_avg_1min']:.2f} before, {r['load_avg_1min_after']:.2f} after)")
    print(f"   {'thr':>3}{'B':>5}{'ms/call':>9}{'min ms':>8}{'max ms':>8}"
          f"{'int/s/form':>11}{'B*int/s':>9}")
    for w in r["rows"]:
        print(f"   {w['threads']:>3}{w['n_formations']:>5}{w['wall_ms_per_call']:>9.3f}"
              f"{w['wall_ms_per_call_min']:>8.3f}{w['wall_ms_per_call_max']:>8.3f}"
              f"{w['intervals_per_s_per_formation']:>11.0f}{w['formation_intervals_per_s']:>9.0f}")
    print("   (int = one 0.25-day interval, i.e. one environment step of every formation, "
          "with the observation, reward and metrics)")
    serial = {w["n_formations"]: w["wall_ms_per_call"] for w in r["rows"] if w["threads"] == 1}
    slow = [w["n_formations"] for w in r["rows"]
            if w["threads"] > 1 and w["wall_ms_per_call"] > 3 * serial[w["n_formations"]]]
    if slow:
        print(f"   note: threaded calls slower than serial ones by > 3x for B = {slow}: another "
              "process holds a CPU and each parallel region waits for its descheduled worker "
              "thread (~one scheduler time slice per call)")


# ----------------------------------------------------------------------------
# Driver
# ----------------------------------------------------------------------------


def _load() -> float:
    """1-minute load average (a busy machine inflates the threaded timings)."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def _ok(flag: bool) -> str:
    return "met" if flag else "NOT met"


def _pair(v) -> str:
    return ", ".join(f"{x:.2e}" for x in v)


def summary(res: dict) -> list[tuple[str, str, str, str]]:
    r1, r2 = res["rhs"], res["retrieval"]
    g = r2["ref_1e-10"]
    e = g["fast_error"]
    match = max(r1["match_random_n2"]["rel_dy"], r1["match_random_n2"]["rel_tension"],
                r1["match_fixed"]["rel_dy"], r1["match_fixed"]["rel_tension"])
    rows = [
        ("RHS (a) compiled loop [us/call]", f"{r1['kernel_loop_us']:.3f}",
         f"<= {GOAL_RHS_SINGLE_US}", _ok(r1["kernel_loop_us"] <= GOAL_RHS_SINGLE_US)),
        ("RHS (b) from Python [us/call]", f"{r1['kernel_python_us']:.3f}", "-", "-"),
        ("RHS (c) batch 1024 [us/formation]", f"{r1['kernel_batch_us']:.3f}",
         f"<= {GOAL_RHS_BATCH_US}", _ok(r1["kernel_batch_us"] <= GOAL_RHS_BATCH_US)),
        ("RHS (d) numpy single [us/call]", f"{r1['numpy_single_us']:.2f}", "-", "-"),
        ("RHS (d) numpy batch 1024 [us/formation]", f"{r1['numpy_batch_us']:.3f}", "-", "-"),
        ("numpy/compiled single (d)/(a)", f"{r1['numpy_single_us'] / r1['kernel_loop_us']:.0f}x",
         "-", "-"),
        ("numpy/compiled batch (d)/(c)", f"{r1['numpy_batch_us'] / r1['kernel_batch_us']:.1f}x",
         "-", "-"),
        ("numpy vs kernel max rel diff", f"{match:.1e}", f"<= {GOAL_NUMPY_MATCH:g}",
         _ok(match <= GOAL_NUMPY_MATCH)),
        ("retrieval fast CPU [s]", f"{r2['fast']['cpu_s']:.3f}", "-", "-"),
        ("retrieval ref 1e-10 CPU [s]", f"{g['cpu_s']:.3f}", "-", "-"),
        ("speedup fast / ref 1e-10", f"{g['speedup_fast']:.1f}x", f">= {GOAL_SPEEDUP:g}x",
         _ok(g["speedup_fast"] >= GOAL_SPEEDUP)),
        ("theta' rel err vs ref 1e-10", f"{max(e['spin_rel']):.1e}", f"<= {GOAL_SPIN_REL:g}",
         _ok(max(e["spin_rel"]) <= GOAL_SPIN_REL)),
        ("phi err vs ref 1e-10 [deg]", f"{max(e['phi_deg']):.1e}", f"<= {GOAL_PHI_DEG:g}",
         _ok(max(e["phi_deg"]) <= GOAL_PHI_DEG)),
    ]
    if "ref_1e-13" in r2:
        h = r2["ref_1e-13"]
        rows += [
            ("retrieval ref 1e-13 CPU [s]", f"{h['cpu_s']:.3f}", "-", "-"),
            ("speedup fast / ref 1e-13", f"{h['speedup_fast']:.1f}x", "-", "-"),
            ("theta' rel err vs ref 1e-13", f"{max(h['fast_error']['spin_rel']):.1e}", "-", "-"),
            ("phi err vs ref 1e-13 [deg]", f"{max(h['fast_error']['phi_deg']):.1e}", "-", "-"),
        ]
    for w in res["advance"]["rows"]:
        rows.append((f"FormationBatch {w['threads']} thr B={w['n_formations']} [int/s/formation]",
                     f"{w['intervals_per_s_per_formation']:.0f}", "-", "-"))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="shorter timings, skip the rtol 1e-13 reference (< 30 s)")
    ap.add_argument("--json", metavar="PATH", help="also write the numbers as JSON to PATH")
    args = ap.parse_args(argv)
    wall0 = time.perf_counter()
    print(f"tether-gym physics benchmark ({'quick' if args.quick else 'full'}): "
          f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"{platform.machine()}, {os.cpu_count()} CPUs, {numba.config.NUMBA_NUM_THREADS} numba "
          f"threads, load average {_load():.2f}")
    res = {"quick": args.quick}
    res["rhs"] = bench_rhs(args.quick)
    print_rhs(res["rhs"])
    res["retrieval"] = bench_retrieval(args.quick)
    print_retrieval(res["retrieval"])
    res["advance"] = bench_advance(args.quick)
    print_advance(res["advance"])
    res["wall_s"] = time.perf_counter() - wall0

    rows = summary(res)
    res["summary"] = [dict(zip(("metric", "value", "goal", "status"), r, strict=True))
                      for r in rows]
    w0 = max(len(r[0]) for r in rows)
    print(f"\nSummary (total wall time {res['wall_s']:.1f} s)")
    print(f"   {'metric':<{w0}}  {'value':>10}  {'goal':>9}  status")
    for name, val, goal, status in rows:
        print(f"   {name:<{w0}}  {val:>10}  {goal:>9}  {status}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=2)
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
