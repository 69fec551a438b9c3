"""
Reports of seed 004's two cases (Liu, Jiang, Patton, Zhang, IEEE TCNS 2018, Sec. V).

Each case is run in four variants, all offline by the same engine (and, where a bag is
given, compared with a ROS run of the same scenario):

* ``printed``: the paper's printed gains with the hierarchical controller (Case 1:
  Eq. (12), Case 2: Eqs. (21)-(22));
* ``decentralised``: the baseline of the paper's ref. [15] with the printed ``K_x``;
* ``verified``: the package's verified design (``design/output_coupled_ftc_verified.py``);
* ``verified_decentralised``: the verified ``K_x`` without the neighbour term (built
  here from the verified scenario by switching ``controller.type`` to
  ``decentralised_ftc``, same gains file).

The report redraws Fig. 4 / Fig. 8 (faults and their estimates), Figs. 5-7 / 9-11
(states, hierarchical against [15]) and, for Case 2, ``d_i(t)`` with the box the
verified certificate covers; it measures what the paper only shows (fault-estimation
RMSE per window between the fault switches, peaks and settling of the states, the
achieved ``||z||_2 / ||d||_2``), states the design facts (the printed LMIs' diagnoses,
the verified design's steps and gains, a certificate attempt for the printed gains) and
sets the paper's claims against our numbers with verdicts derived from them by rules
written into the report.

Conventions (each restated in the report):

* **Windows.** The faults change shape at 8, 20 (and 40) s (notes_004 5.1.4, 5.2.5).
  Window ``k`` is ``[s_k + 2 s, s_k+1)`` with ``s_0 = 0`` (the last one closed at the
  run's end): the first :data:`SKIP` seconds after a switch (and after t = 0, where the
  observer starts from ``f_hat = 0``) are transients and are left out.
* **Identifiable fault (Case 1).** ``F = B`` has rank 3, so only ``B^+ B f`` can be
  estimated (notes 6.3.1); errors are given against ``f`` and against ``B^+ B f``.
* **Attenuation.** ``z = C_x x + C_e e`` per agent with the weights of the verified
  scenario's ``design:`` section, ``e = [x - x_hat; f_r - f_hat_r]`` in the observer's
  fault coordinates (``f_r = K_f^+ f``, ``K_f = B^+ F``) and ``d = f_r'`` by backward
  differences with ``f_r = 0`` before t = 0. A jump of ``f`` becomes one pulse of height
  ``Delta f / dt``, so the whole-run ratio depends on ``dt``; it is also given over the
  windows above only (no pulse inside).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path
import re
import warnings

from ft_formation.core import metrics
from ft_formation.report.plot import save_figure
import numpy as np

#: The four runs of a case, in report order.
VARIANTS = ('printed', 'decentralised', 'verified', 'verified_decentralised')
#: Fault switch times (s) of each case (notes_004 5.1.4, 5.2.5).
SWITCH_TIMES = {1: (8.0, 20.0), 2: (8.0, 20.0, 40.0)}
#: Faulty channels (1-based agent, 1-based input channel) of each case.
FAULT_CHANNELS = {1: ((1, 2), (3, 4)), 2: ((1, 1), (2, 1), (3, 1))}
#: Seconds after a switch (and after t = 0) left out of the window metrics.
SKIP = 2.0
#: "Good tracking": window RMSE at most this fraction of the channel's peak |f|.
TRACK_TOL = 0.10
#: Settling band: this fraction of the larger peak of the two runs compared.
SETTLE_FRACTION = 0.10
#: A peak counts as smaller when below (1 - PEAK_MARGIN) times the other.
PEAK_MARGIN = 0.01
#: The paper's gamma_c (Case 1) and gamma_d (Case 2), notes 5.1.5 / 5.2.6.
PAPER_GAMMA = 0.1
_TOL = 1e-9

_STATES = {1: ('psi', 'theta', 'phi', "psi'", "theta'", "phi'"),
           2: ('Delta delta', 'Delta omega', 'Delta P_m', 'Delta X_e')}
_UNITS = {1: 'V', 2: 'p.u.'}
_TITLES = {1: 'Case 1: three quadrotor attitude agents (constant-gain FTC, Theorem 4.1)',
           2: 'Case 2: three-machine power system (node-based FTC, Theorem 4.2)'}
_LABELS = {'printed': 'printed gains (hierarchical)', 'decentralised': '[15], printed K_x',
           'verified': 'verified design', 'verified_decentralised': 'verified K_x, no K_g'}
_COLOURS = {'printed': 'tab:blue', 'decentralised': 'tab:orange', 'verified': 'tab:green',
            'verified_decentralised': 'tab:red'}


# ------------------------------------------------------------------- scenarios

def handles(scenario) -> bool:
    """Return whether ``scenario`` is one of this study's cases (an output-coupled law)."""
    return getattr(scenario.controller, 'law', None) is not None


def case_of(name: str) -> int:
    """
    Return the case number of a case scenario name ``liu2018_case<k>_...``.

    Raises
    ------
    ValueError
        The name is not of that form or the case is not 1 or 2.

    """
    found = re.match(r'liu2018_case(\d+)_', str(name))
    if not found or int(found.group(1)) not in SWITCH_TIMES:
        raise ValueError(f'not a case scenario name of this study (liu2018_case1_* or '
                         f'liu2018_case2_*): {name!r}')
    return int(found.group(1))


def variant_of(name: str) -> str:
    """Return the variant (``printed``, ``verified``, ...) of a case scenario name."""
    case = case_of(name)
    rest = str(name)[len(f'liu2018_case{case}_'):]
    if rest not in VARIANTS:
        raise ValueError(f'unknown seed 004 variant {rest!r} in {name!r}; expected one of '
                         f'{", ".join(VARIANTS)}')
    return rest


def _check_case(case) -> int:
    if case not in SWITCH_TIMES:
        raise ValueError(f'unknown seed 004 case {case!r}; expected 1 or 2')
    return int(case)


def decentralised_variant(scenario):
    """
    Return ``scenario`` with ref. [15]'s baseline controller and the same ``K_x``.

    Built from the scenario's raw mapping (``controller.type: decentralised_ftc``,
    the same ``controller.gains``, its other keys dropped) by the loader, so the gains
    file resolves as in the original file; the duration of ``scenario`` is kept.
    """
    from ft_formation.core.scenario import scenario_from_dict
    data = copy.deepcopy(dict(scenario.raw))
    data['controller'] = {'type': 'decentralised_ftc',
                          'gains': copy.deepcopy(scenario.raw['controller']['gains'])}
    data['name'] = f'{scenario.name}_decentralised'
    data['description'] = (f'{scenario.name} with the decentralised baseline of ref. [15] '
                           '(no neighbour term), same K_x.')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)
        built = scenario_from_dict(data, scenario.file)
    return dataclasses.replace(built, duration=scenario.duration)


def case_scenarios(case: int, params_dir, duration: float | None = None) -> dict:
    """
    Load the four variants of a case from ``params_dir``.

    Parameters
    ----------
    case : int
        1 or 2.
    params_dir : path
        Directory of ``case<k>_{printed,decentralised,verified}.yaml``.
    duration : float, optional
        Override of every variant's duration (s).

    Returns
    -------
    dict
        Variant name to Scenario (:data:`VARIANTS`).

    """
    from ft_formation.core.scenario import load_scenario
    case = _check_case(case)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)   # reported in the design section
        for variant in VARIANTS[:3]:
            out[variant] = load_scenario(Path(params_dir) / f'case{case}_{variant}.yaml')
    if duration:
        out = {k: dataclasses.replace(v, duration=float(duration)) for k, v in out.items()}
    out['verified_decentralised'] = decentralised_variant(out['verified'])
    return out


def zero_state_variant(scenario):
    """Return the scenario started at the origin, ``x_i(0) = x_hat_i(0) = 0`` (Def. 2.1)."""
    return dataclasses.replace(scenario, x0=np.zeros_like(np.asarray(scenario.x0, float)))


def run_variants(scenarios: dict, progress=None) -> dict:
    """Simulate every scenario offline; return variant name to Trace."""
    from ft_formation.core.engine import simulate
    say = progress or (lambda line: None)
    out = {}
    for name, scenario in scenarios.items():
        say(f'{scenario.name}: offline run ({scenario.duration:g} s)')
        out[name] = simulate(scenario)
    return out


# -------------------------------------------------------------------- measures
def windows(case: int, t_end: float, skip: float = SKIP) -> list:
    """
    Return the metric windows ``[(t0, t1), ...]`` between the fault switches.

    Window ``k`` is ``[s_k + skip, s_k+1)`` with ``s_0 = 0`` and the switch times of the
    case before ``t_end``; the last one ends at ``t_end`` (included).
    """
    edges = [0.0] + [s for s in SWITCH_TIMES[_check_case(case)] if s < t_end] + [t_end]
    return [(a + skip, b) for a, b in zip(edges[:-1], edges[1:]) if a + skip < b]


def window_mask(t, window, last: bool) -> np.ndarray:
    """Return the ticks of ``[t0, t1)`` (``[t0, t1]`` for the last window)."""
    t = np.asarray(t, dtype=float)
    upper = (t <= window[1] + _TOL) if last else (t < window[1] - _TOL)
    return (t >= window[0] - _TOL) & upper


def _window_masks(case, trace) -> list:
    t = np.asarray(trace.t, dtype=float)
    wins = windows(case, float(t[-1]))
    return wins, [window_mask(t, w, k == len(wins) - 1) for k, w in enumerate(wins)]


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(values ** 2))) if values.size else math.nan


def projector(B) -> np.ndarray:
    """Return ``B^+ B``: the part of an input-units fault the plant (and a UIO) sees."""
    B = np.asarray(B, dtype=float)
    return np.linalg.pinv(B) @ B


def fault_errors(case: int, trace, B=None) -> dict:
    """
    Return the fault-estimation RMSE of every faulty channel per window.

    Parameters
    ----------
    case : int
        1 or 2 (channels :data:`FAULT_CHANNELS`, windows :func:`windows`).
    trace : Trace
        The run (``f_true``, ``f_hat`` in input units).
    B : array_like, optional
        Input matrix; with it the RMSE against the identifiable projection
        ``B^+ B f`` is given too.

    Returns
    -------
    dict
        ``windows``; ``channels``: ``{(agent, channel): {'true': [...], 'projected': [...]
        or None, 'peak': max |f|}}`` (1-based), RMSE of ``f_hat - f`` (and of
        ``f_hat - B^+ B f``) over the finite ticks of each window.

    """
    case = _check_case(case)
    wins, masks = _window_masks(case, trace)
    f_true = np.asarray(trace.f_true, dtype=float)
    f_hat = np.asarray(trace.f_hat, dtype=float)
    proj = None if B is None else f_true @ projector(B).T
    out = {}
    for agent, channel in FAULT_CHANNELS[case]:
        if agent not in trace.agent_ids or channel > f_true.shape[2]:
            continue
        a, c = trace.agent_ids.index(agent), channel - 1
        true = [_rms(f_hat[a, m, c] - f_true[a, m, c]) for m in masks]
        projected = (None if proj is None
                     else [_rms(f_hat[a, m, c] - proj[a, m, c]) for m in masks])
        out[(agent, channel)] = {'true': true, 'projected': projected,
                                 'peak': float(np.nanmax(np.abs(f_true[a, :, c])))}
    return {'windows': wins, 'channels': out}


def projection_slopes(case: int, trace) -> dict:
    """
    Return, per faulty channel, the least-squares slopes of ``f_hat_i`` on ``f_ic``.

    Over ``t >= SKIP``: ``f_hat_ij ~ k_j f_ic`` for every channel j of the agent. With
    F = B of rank 3 (Case 1) the projection predicts ``k_c = 0.75``, ``k_j = -0.25``.
    """
    t = np.asarray(trace.t, dtype=float)
    out = {}
    for agent, channel in FAULT_CHANNELS[_check_case(case)]:
        if agent not in trace.agent_ids:
            continue
        a = trace.agent_ids.index(agent)
        f = np.asarray(trace.f_true[a, :, channel - 1], dtype=float)
        fh = np.asarray(trace.f_hat[a], dtype=float)
        ok = (t >= SKIP) & np.isfinite(f) & np.all(np.isfinite(fh), axis=1)
        denom = float(np.sum(f[ok] ** 2))
        out[(agent, channel)] = ([float(np.sum(f[ok] * fh[ok, j]) / denom)
                                  for j in range(fh.shape[1])] if denom > 0 else None)
    return out


def state_comparison(proposed, baseline) -> list:
    """
    Compare the states of two runs component by component.

    For component c, ``a_c(t) = max_i |x_ic(t)|``: ``peak`` (max over the run), the
    settling time of ``a_c`` (:func:`ft_formation.core.metrics.settling`) in the common
    band ``SETTLE_FRACTION * max(peak of either run)``, NaN if it never settles, and the
    RMS of ``a_c`` over the last quarter of the run. ``faster``: settles earlier (a run
    that settles beats one that does not; if neither settles, the smaller last-quarter
    RMS); ``smaller_peak``: peak below ``(1 - PEAK_MARGIN)`` times the baseline's.

    Returns
    -------
    list of dict
        One per state component.

    """
    t = np.asarray(proposed.t, dtype=float)
    tail = t >= t[-1] - metrics.DEFAULT_WINDOW_FRACTION * (t[-1] - t[0]) - _TOL
    rows = []
    for c in range(proposed.x.shape[2]):
        amps = [np.nanmax(np.abs(np.asarray(tr.x[:, :, c], float)), axis=0)
                for tr in (proposed, baseline)]
        peaks = [float(np.nanmax(a)) for a in amps]
        band = SETTLE_FRACTION * max(peaks)
        settle = [metrics.settling(t, a, threshold=band)['time'] if band > 0 else 0.0
                  for a in amps]
        tails = [_rms(a[tail]) for a in amps]
        sp, sb = settle
        if math.isfinite(sp) and math.isfinite(sb):
            faster = sp < sb
        elif math.isfinite(sp) or math.isfinite(sb):
            faster = math.isfinite(sp)
        else:
            faster = tails[0] < tails[1]
        rows.append({'component': c, 'peak': peaks, 'band': band, 'settling': settle,
                     'tail_rms': tails, 'faster': bool(faster),
                     'smaller_peak': bool(peaks[0] < (1.0 - PEAK_MARGIN) * peaks[1])})
    return rows


def fault_coordinates(scenario) -> np.ndarray:
    """Return ``K_f^+`` (``f_r = K_f^+ f``, ``K_f = B^+ F``): the observer's fault coordinates."""
    B = np.asarray(scenario.model.B, dtype=float)
    F = scenario.observer.params.get('F')
    F = B if F is None else np.asarray(F, dtype=float)
    return np.linalg.pinv(np.linalg.pinv(B) @ F)


def performance_weights(design: dict) -> tuple:
    """Return ``(C_x, C_e)`` of ``z_i = C_x x_i + C_e e_i`` from a ``design:`` mapping."""
    cx = np.atleast_2d(np.asarray(design['Cxc0'], dtype=float))
    ce = np.hstack([np.atleast_2d(np.asarray(design['Cecx'], dtype=float)),
                    np.atleast_2d(np.asarray(design['Cecf'], dtype=float))])
    return cx, ce


def attenuation(trace, scenario, design: dict, smooth=None) -> dict:
    """
    Return the achieved ``||z||_2 / ||d||_2`` of a run (Definition 2.1's ratio).

    Parameters
    ----------
    trace : Trace
        The run.
    scenario : Scenario
        Its scenario (``B`` and the observer's ``F``: the fault coordinates).
    design : dict
        ``Cxc0``, ``Cecx``, ``Cecf`` (the ``design:`` section of the verified scenario).
    smooth : list of (float, float), optional
        Windows for the ratio without the switch pulses (:func:`windows`); default none.

    Returns
    -------
    dict
        ``z_l2``, ``d_l2``, ``ratio`` over the whole run; ``z_l2_smooth``, ``d_l2_smooth``,
        ``ratio_smooth`` over the windows; ``pulses``: ``[(t, max |d|)]`` of the ticks where
        ``|d|`` exceeds 100 times its median (the jumps).

    """
    dt = float(trace.dt)
    coords = fault_coordinates(scenario)
    f_r = np.asarray(trace.f_true, float) @ coords.T
    e = np.concatenate([np.asarray(trace.x, float) - np.asarray(trace.x_hat, float),
                        f_r - np.asarray(trace.f_hat, float) @ coords.T], axis=2)
    cx, ce = performance_weights(design)
    z = np.asarray(trace.x, float) @ cx.T + e @ ce.T
    before = np.concatenate([np.zeros_like(f_r[:, :1]), f_r[:, :-1]], axis=1)
    d = (f_r - before) / dt
    zsq = np.sum(z ** 2, axis=(0, 2))
    dsq = np.sum(d ** 2, axis=(0, 2))
    ok = np.isfinite(zsq) & np.isfinite(dsq)
    t = np.asarray(trace.t, dtype=float)

    def ratio(mask):
        zl, dl = math.sqrt(float(np.sum(zsq[mask])) * dt), math.sqrt(float(np.sum(dsq[mask])) * dt)
        return zl, dl, (zl / dl if dl > 0 else math.nan)

    out = dict(zip(('z_l2', 'd_l2', 'ratio'), ratio(ok)))
    smooth_mask = np.zeros_like(ok)
    for k, w in enumerate(smooth or []):
        smooth_mask |= window_mask(t, w, k == len(smooth) - 1)
    out.update(zip(('z_l2_smooth', 'd_l2_smooth', 'ratio_smooth'),
                   ratio(ok & smooth_mask) if smooth else (math.nan,) * 3))
    dmax = np.sqrt(dsq)
    level = 100.0 * max(float(np.median(dmax[ok])), 1e-12) if ok.any() else math.inf
    out['pulses'] = [(float(t[k]), float(dmax[k])) for k in np.flatnonzero(ok & (dmax > level))]
    return out


def d_box_check(trace, box) -> dict:
    """
    Return whether every recorded ``d_i(t)`` stayed in ``box = [lo, hi]``.

    Returns
    -------
    dict
        ``inside`` (bool), ``min``, ``max`` (over agents and finite ticks), ``box``.

    Raises
    ------
    ValueError
        The trace has no coupling record or the box is not ``lo <= hi``.

    """
    lo, hi = float(box[0]), float(box[1])
    if not lo <= hi:
        raise ValueError(f'box must have lo <= hi, got {box!r}')
    if trace.coupling is None or not np.any(np.isfinite(trace.coupling)):
        raise ValueError('the trace has no coupling (d_i) record')
    vals = np.asarray(trace.coupling, dtype=float)
    vals = vals[np.isfinite(vals)]
    low, high = float(vals.min()), float(vals.max())
    return {'inside': bool(low >= lo and high <= hi), 'min': low, 'max': high,
            'box': [lo, hi]}


def ros_comparison(offline, ros) -> dict:
    """
    Return how a ROS run of a scenario differs from the offline run of the same scenario.

    ``max_abs``: max ``|x_ros - x_offline|`` over agents, finite ticks and components;
    ``rms_diff``: per agent the RMS of ``||x_ros - x_offline||``; ``rms_offline``,
    ``rms_ros``: per agent the RMS state norm after 0.5 s; ``ticks``: the share of ticks
    the ROS trace recorded.
    """
    if tuple(offline.agent_ids) != tuple(ros.agent_ids):
        raise ValueError(f'agent sets differ: {offline.agent_ids} vs {ros.agent_ids}')
    k = min(offline.x.shape[1], ros.x.shape[1])
    diff = np.asarray(ros.x[:, :k], float) - np.asarray(offline.x[:, :k], float)
    after = np.asarray(offline.t[:k]) > 0.5
    norm_diff = np.linalg.norm(diff, axis=2)
    return {
        'max_abs': float(np.nanmax(np.abs(diff))),
        'rms_diff': [_rms(row) for row in norm_diff],
        'rms_offline': [_rms(row[after]) for row in np.linalg.norm(offline.x[:, :k], axis=2)],
        'rms_ros': [_rms(row[after]) for row in np.linalg.norm(ros.x[:, :k], axis=2)],
        'ticks': float(np.mean(np.all(np.isfinite(ros.x[:, :k]), axis=2))),
    }


def physics_counters(bag_dir) -> dict:
    """
    Return the physics-input counters of a ROS run (seed 004 with an interaction).

    From each agent's last ``/diagnostics`` status: ``physics.<j>.used``, ``.late`` (an
    older state than ``t_k`` had to be used) and ``.max_lag_ticks``, summed (max for the
    lag) over the agents and their coupled agents. ``{}`` when the bag has none or cannot
    be read (the report then leaves the row out).
    """
    from ft_formation.report.bag import last_agent_diagnostics
    try:
        last = last_agent_diagnostics(bag_dir)
    except Exception:  # noqa: BLE001 - a report row, never fatal
        return {}
    out = {'used': 0, 'late': 0, 'max_lag_ticks': 0}
    found = False
    for values in last.values():
        for key, value in values.items():
            name = key.rsplit('.', 1)[-1]
            if key.startswith('physics.') and name in out:
                found = True
                try:
                    num = int(float(value))
                except ValueError:
                    continue
                out[name] = max(out[name], num) if name == 'max_lag_ticks' else out[name] + num
    return out if found else {}


# ----------------------------------------------------------------------- design
def observer_gains(scenario) -> tuple:
    """Return the UIO's ``H, J_1`` as the scenario builds them (agent 1's observer)."""
    from ft_formation.core.agent import AgentCore
    mats = AgentCore(scenario, 0).observer.matrices
    return np.asarray(mats.H, float), np.asarray(mats.J1, float)


def design_problem(verified):
    """Return the :class:`OutputCoupledProblem` of a case from its verified scenario file."""
    from ft_formation.design import from_scenario as fs
    from ft_formation.design import output_coupled_ftc_scenario as ss
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)
        scenario, spec = fs.load_for_design(verified.file)
    return ss.problem_from_scenario(scenario, spec)


def printed_formulations(case: int) -> list:
    """Return ``[(design.method, OutputCoupledProblem)]`` of the printed theorems of a case."""
    from ft_formation.studies.liu2018 import cases as printed_cases
    if _check_case(case) == 1:
        return [('output_coupled_constant_lmi', printed_cases.case1_printed())]
    return [('output_coupled_adaptive_lmi', printed_cases.case2_printed('thm42')),
            ('output_coupled_adaptive_lmi_lambda2', printed_cases.case2_printed('cor41'))]


def _coupling_gain(scenario) -> np.ndarray:
    ctrl = scenario.controller
    if ctrl.Kc is None:
        return np.zeros((scenario.model.q, scenario.model.p))
    return np.asarray(ctrl.Kc, dtype=float)


def slowest_eigenvalue(pb, scenario) -> complex:
    """Return the slowest eigenvalue of agents + UIOs (``xi = 0``, ``d_i = g = 1``)."""
    from ft_formation.design import output_coupled_ftc_lmi as s4
    H, J1 = observer_gains(scenario)
    mat = s4.closed_loop_matrix(pb, np.asarray(scenario.controller.Kx, float),
                                _coupling_gain(scenario), H, J1)
    eig = np.linalg.eigvals(mat)
    return complex(eig[int(np.argmax(eig.real))])


def common_mode_gain(pb, scenario, omegas=None) -> tuple:
    """
    Return a lower bound of the network's ``||z||_2 / ||d||_2``: the common-mode gain.

    When every agent has the same state, observer error and fault derivative, the
    neighbour term vanishes (``L 1 = 0``; Eq. (22) keeps ``d_i`` constant) and so does the
    interaction (``sin 0 = 0``), so the network runs N copies of one decentralised agent
    ``x' = (A - B K_x) x + B K e``, ``e' = M e + Dbar d``, ``z = C_x x + C_e e`` (Eq. (14)
    with ``xi = 0``); its gain from ``d`` to ``z`` is reached by the network. Returns
    ``(max_w sigma_max(G(jw)), w)`` over the grid ``omegas`` (default ``0`` and 3000
    points from 1e-4 to 1e3 rad/s): a lower bound of the agent's H-inf norm, hence of
    the network's induced norm, the same with and without the neighbour term.
    """
    from ft_formation.core.uio_gains import augment, observer_matrices
    H, J1 = observer_gains(scenario)
    aug = augment(pb.A, pb.B, pb.C, pb.F)
    obs = observer_matrices(aug, H, J1)
    Kx = np.asarray(scenario.controller.Kx, dtype=float)
    n, na = pb.n, obs.M.shape[0]
    acl = np.block([[pb.A - pb.B @ Kx, pb.B @ np.hstack([Kx, pb.Kf])],
                    [np.zeros((na, n)), obs.M]])
    bd = np.vstack([np.zeros((n, pb.q)), aug.Dbar])
    cz = np.hstack([pb.Cxc0, pb.Cecx, pb.Cecf])
    grid = (np.concatenate([[0.0], np.logspace(-4, 3, 3000)]) if omegas is None
            else np.asarray(omegas, dtype=float))
    eye = np.eye(acl.shape[0])
    gains = [float(np.linalg.svd(cz @ np.linalg.solve(1j * w * eye - acl, bd),
                                 compute_uv=False)[0]) for w in grid]
    k = int(np.argmax(gains))
    return gains[k], float(grid[k])


def printed_certificate(case: int, pb, printed, trace=None):
    """
    Try the closed-loop certificate of the verified route on the PRINTED gains.

    ``certify_closed_loop`` with the printed ``K_x``, ``K_g`` (``L_d``), the printed
    scenario's observer ``H, J_1`` and the problem ``pb`` (the verified scenario's data:
    weights, the provable interaction bound); Case 2 over the box ``[min, max]`` of the
    ``d_i(t)`` of ``trace`` (the printed run), else ``[d0, d0]``.
    """
    from ft_formation.design import output_coupled_ftc_verified as sv
    H, J1 = observer_gains(printed)
    ctrl = printed.controller
    box = None
    if _check_case(case) == 2:
        if trace is not None and trace.coupling is not None:
            chk = d_box_check(trace, (-math.inf, math.inf))
            box = (chk['min'], chk['max'])
        else:
            box = (min(ctrl.d0), max(ctrl.d0))
    cert = sv.certify_closed_loop(pb, ctrl.Kx, _coupling_gain(printed), H, J1,
                                  g=ctrl.g or 1.0, d_box=box, name='printed gains')
    return cert, box


def _fmt(value, spec='.4g') -> str:
    if value is None:
        return 'none'
    if isinstance(value, complex):
        if abs(value.imag) < 1e-12:
            return format(value.real, spec)
        return f'{format(value.real, spec)} {"+-"[value.imag < 0]} {abs(value.imag):.4g}j'
    if isinstance(value, float) and math.isnan(value):
        return 'n/a'
    return format(value, spec)


def _matrix_block(name, mat) -> list:
    text = np.array2string(np.asarray(mat, float), precision=4, suppress_small=True,
                           max_line_width=96)
    return [f'{name} =', '```', text, '```']


def design_section(case: int, scenarios: dict, traces: dict, solve: bool = False,
                   certify: bool = True, progress=None, pb=None) -> tuple:
    """
    Return the Markdown lines of the design section and the facts the claims use.

    Parameters
    ----------
    case : int
        1 or 2.
    scenarios, traces : dict
        The variants (:data:`VARIANTS`).
    solve : bool
        Run the solver on the printed LMIs (minutes); else the structural proof only.
    certify : bool
        Try the closed-loop certificate of the printed gains (Case 2: about a minute).
    progress : callable, optional
        Called with a line of text.
    pb : OutputCoupledProblem, optional
        The case's problem (default :func:`design_problem` of the verified scenario).

    Returns
    -------
    lines : list of str
        Markdown.
    facts : dict
        ``printed`` (per formulation: ``proven``, ``status``, ``feasible``),
        ``certificate`` (of the printed gains, or None), ``meta`` (the verified gains
        file's), ``pb``.

    """
    from ft_formation.design import output_coupled_ftc_lmi as s4
    say = progress or (lambda line: None)
    facts = {'printed': {}, 'certificate': None, 'box': None}
    lines = ['## Design', '',
             '### The printed formulations', '',
             ('The solver was run on each printed LMI (`--search`).' if solve else
              'The solver was NOT run on the printed LMIs (that takes minutes; '
              '`ft-formation reproduce ... --search` runs it): the table gives the '
              'structural proof of infeasibility from '
              '`design/output_coupled_ftc_lmi.diagnose`, each '
              'cause a necessary condition of the LMI violated for every choice of the '
              'decision variables.'), '']
    for method, printed_pb in printed_formulations(case):
        say(f'{method}: diagnosis{" and solve" if solve else ""}')
        res = s4.design_constant_gain(printed_pb, solve_if_proven=solve)
        proven = bool(res.diagnosis)
        status = ('not solved: proven infeasible' if res.solve is None
                  else f'{res.solve.solver} {res.solve.status} ({res.solve.time_s:.1f} s)')
        facts['printed'][method] = {'proven': proven, 'status': status,
                                    'feasible': bool(res.feasible)}
        lines += [f'**{method}** ({printed_pb.name}): solver: {status}; certified: '
                  f'{"yes" if res.feasible else "no"}. Causes found:', '']
        lines += [f'* {line}' for line in res.diagnosis] or ['* none found']
        lines.append('')
    verified = scenarios['verified']
    meta = dict((verified.controller.gains_file or {}).get('meta') or {})
    facts['meta'] = meta
    lines += ['### The verified design', '',
              f'Gains file: `{(verified.controller.gains_file or {}).get("file")}` '
              f'(`ft-formation design {verified.file}`), law `{meta.get("law")}`.', '',
              '| step | status | solver | time (s) | value | min margin |',
              '|---|---|---|---|---|---|']
    for st in meta.get('steps') or []:
        lines.append(f'| {st.get("name")} | {st.get("status")} | {st.get("solver")} '
                     f'| {_fmt(st.get("time_s"), ".3g")} | {_fmt(st.get("value"))} '
                     f'| {_fmt(st.get("min_margin"), ".3g")} |')
    lines += ['', f'Certified ||z||_2 / ||d||_2 < {_fmt(meta.get("gamma_certified"))} '
              f'(Definition 2.1); the same gains without the neighbour term: '
              f'< {_fmt(meta.get("gamma_baseline"))}.']
    if meta.get('d_box'):
        lines.append(f'Node-based law: certified for every d_i(t) in {meta["d_box"]} '
                     f'(all vertices, one common Lyapunov matrix); cancellation residual '
                     f'||Q B L_d - C^T Xi_d|| / ||Q B L_d|| = '
                     f'{_fmt(meta.get("cancellation_residual"), ".3g")} (the paper\'s own '
                     'argument needs 0; the box certificate does not).')
    ctrl = verified.controller
    H, J1 = observer_gains(verified)
    lines += ['']
    lines += _matrix_block('K_x', ctrl.Kx)
    lines += _matrix_block('K_g' if case == 1 else 'L_d', _coupling_gain(verified))
    if ctrl.Xi is not None:
        lines += _matrix_block('Xi_d', ctrl.Xi)
    lines += _matrix_block('H', H) + _matrix_block('J_1', J1)
    pb = design_problem(verified) if pb is None else pb
    facts['pb'] = pb
    lines += ['', '### Closed-loop eigenvalues and a certificate for the printed gains', '',
              'Slowest eigenvalue of the N agents + N UIOs (Eqs. (1), (4), (12) / (21) with '
              'd_i = 1, xi = 0, built from the physical equations):', '',
              '| variant | slowest eigenvalue |', '|---|---|']
    for variant in VARIANTS:
        lines.append(f'| {_LABELS[variant]} '
                     f'| {_fmt(slowest_eigenvalue(pb, scenarios[variant]))} |')
    if certify:
        say('certificate attempt for the printed gains')
        cert, box = printed_certificate(case, pb, scenarios['printed'], traces.get('printed'))
        facts['certificate'], facts['box'] = cert, box
        where = ('' if box is None else
                 f" for every d_i(t) in [{box[0]:.6g}, {box[1]:.6g}] (the printed run's "
                 'observed range)')
        verdict = (f'certified gamma = {cert.gamma:.4g}' if cert.feasible else
                   f'no certificate ({cert.step.status}'
                   f'{", " + cert.step.solver if cert.step.solver else ""})')
        lines += ['', f'`certify_closed_loop` (the bounded-real inequality of the whole '
                  f'closed loop, full Q and P, S-procedure for the interaction bound of the '
                  f'verified scenario) on the printed K_x, {"K_g" if case == 1 else "L_d"} '
                  f"and the printed scenario's placement UIO{where}: **{verdict}**; "
                  f'largest real part of the closed-loop eigenvalues '
                  f'{cert.eig_max:.4g}; solve {cert.step.time_s:.1f} s.']
    else:
        lines += ['', 'Certificate attempt for the printed gains: skipped (`--no-verify`).']
    printed = scenarios['printed']
    rep = getattr(printed, 'interaction_report', None)
    if rep:
        lines += ['', f"Assumption 2.2 with the printed L_a (the printed scenario's bound): "
                  f'largest ratio xi^T xi / x^T E^T E x found = '
                  f'{_fmt(float(rep.get("max_ratio", math.nan)))} (> 1: the bound fails; the '
                  'verified scenario uses the provable Cauchy-Schwarz bound instead).']
    return lines, facts


# ----------------------------------------------------------------------- claims
def _verdict(flags) -> str:
    flags = [bool(f) for f in flags]
    if flags and all(flags):
        return 'holds'
    return 'partly' if any(flags) else 'does not hold'


def _tracking(errors: dict, key: str) -> tuple:
    flags, worst = [], 0.0
    for item in errors['channels'].values():
        for value in item[key] or []:
            rel = value / item['peak'] if item['peak'] > 0 else math.nan
            if math.isfinite(rel):
                flags.append(rel <= TRACK_TOL)
                worst = max(worst, rel)
    return flags, worst


def gamma_verdicts(certified, lower, exact: bool) -> dict:
    """
    Return the verdict on the paper's gamma under each reading (notes 3.1).

    For ``g`` = ``PAPER_GAMMA`` (Definition 2.1) and ``sqrt(PAPER_GAMMA)`` (the printed
    ``-gamma I``): ``holds`` if a certificate gives ``gamma <= g``; ``does not hold`` if a
    lower bound of the induced norm exceeds ``g``, or if the certificate is exact (no
    interaction: the full-matrix bounded-real lemma is necessary and sufficient) and its
    smallest gamma exceeds ``g``; else ``not shown``.
    """
    out = {}
    for g in (PAPER_GAMMA, math.sqrt(PAPER_GAMMA)):
        if certified is not None and certified <= g:
            out[g] = 'holds'
        elif lower is not None and lower > g:
            out[g] = 'does not hold'
        elif exact and certified is not None and math.isfinite(certified):
            out[g] = 'does not hold'
        else:
            out[g] = 'not shown'
    return out


def claims_rows(case: int, data: dict, facts: dict, command: str) -> list:
    """Return the claims table rows (paper's claim, paper, ours, verdict, command)."""
    rows = []

    def row(claim, paper, ours, verdict):
        rows.append(f'| {claim} | {paper} | {ours} | **{verdict}** | `{command}` |')

    fig = 'Fig. 4' if case == 1 else 'Fig. 8'
    runs = (('printed', 'verified') if case == 1 else ('printed', 'decentralised', 'verified'))
    for variant in runs:
        keys = (('true', 'projected') if case == 1 else ('true',))
        for key in keys:
            flags, worst = _tracking(data['faults'][variant], key)
            what = 'f' if key == 'true' else 'the identifiable B^+ B f'
            row(f'"good tracking trajectories of the rated and estimated faults" ({fig}), '
                f'{_LABELS[variant]} against {what}',
                'shown in a figure, no number',
                f'{sum(flags)} of {len(flags)} (channel, window) RMSEs <= {TRACK_TOL:.0%} of '
                f"the channel's peak |f| (worst {worst:.1%})", _verdict(flags))
    pairs = (('printed', 'decentralised'), ('verified', 'verified_decentralised'))
    names = _STATES[case]
    for prop, base in pairs:
        comp = data['states'][(prop, base)]
        if case == 1:
            flags = [r['faster'] for r in comp]
            which = ', '.join(names[r['component']] for r in comp if r['faster']) or 'none'
            row(f'"rapid convergence" of psi, theta, phi and their rates compared with [15] '
                f'(Figs. 5-7): {_LABELS[prop]} vs {_LABELS[base]}', 'shown, no number',
                f'faster in {sum(flags)} of {len(flags)} states ({which})', _verdict(flags))
        else:
            flags = [r['smaller_peak'] for r in comp]
            which = ', '.join(names[r['component']] for r in comp if r['smaller_peak']) or 'none'
            count = sum(flags)
            verdict = 'holds' if count >= 2 else ('partly' if count == 1 else 'does not hold')
            row(f'"smaller amplitudes of the oscillations for several states" compared with '
                f'[15] (Figs. 9-11): {_LABELS[prop]} vs {_LABELS[base]}', 'shown, no number',
                f'smaller peak in {count} of {len(flags)} states ({which})', verdict)
    for method, item in facts.get('printed', {}).items():
        if item['feasible']:
            verdict = 'holds'
        elif item['proven'] or 'infeasible' in item['status']:
            verdict = 'does not hold'
        else:
            verdict = 'not shown'
        row(f'the gains are "derived by solving" the printed LMI ({method})',
            'gains printed', f'{"structural infeasibility proof; " if item["proven"] else ""}'
            f'solver: {item["status"]}', verdict)
    exact = case == 1       # no interaction: the full-matrix bounded-real lemma is exact
    cert = facts.get('certificate')
    printed_gamma = cert.gamma if cert is not None and cert.feasible else None
    meta = facts.get('meta') or {}
    for variant, certified in (('printed', printed_gamma),
                               ('verified', meta.get('gamma_certified'))):
        emp = data['attenuation'].get((variant, 'zero'))
        empirical = emp['ratio'] if emp else None
        common = (data.get('common_mode') or {}).get(variant)
        lower = max([x for x in (empirical, common and common[0]) if x is not None],
                    default=None)
        cert_text = ('no certificate' if certified is None else f'certified {certified:.4g}')
        if variant == 'printed' and cert is None and certified is None:
            cert_text = 'certificate not tried'
        verdicts = gamma_verdicts(certified, lower, exact)
        row(f'H-inf performance gamma = {PAPER_GAMMA:g} ({_LABELS[variant]})',
            f'gamma = {PAPER_GAMMA:g} (or sqrt = {math.sqrt(PAPER_GAMMA):.3f} under the '
            'printed -gamma I)',
            f'{cert_text}; lower bounds: common-mode gain '
            f'{_fmt(common[0] if common else None)}, achieved ratio from the origin '
            f'{_fmt(empirical)}',
            ' / '.join(f'{v} for gamma = {g:.3g}' for g, v in verdicts.items()))
    return rows


# ---------------------------------------------------------------------- figures
def _figure(path, draw, size=(12, 7)):
    save_figure(path, draw, size)


def _switch_lines(ax, case, t_end):
    for s in SWITCH_TIMES[case]:
        if s < t_end:
            ax.axvline(s, color='0.5', lw=0.8, ls=':')


def draw_faults(case: int, scenarios: dict, traces: dict, path) -> None:
    """Fig. 4 / Fig. 8: true fault, identifiable projection (Case 1), estimates."""
    tr0 = traces['printed']
    t = tr0.t
    t_end = float(t[-1])
    proj = projector(scenarios['printed'].model.B)
    chans = FAULT_CHANNELS[case]

    def draw(fig):
        cols = 2 if case == 1 else 1
        rows = 2 if case == 1 else len(chans)
        for k, (agent, channel) in enumerate(chans):
            a, c = tr0.agent_ids.index(agent), channel - 1
            ax = fig.add_subplot(rows, cols, k + 1)
            f = tr0.f_true[a, :, c]
            ax.plot(t, f, 'k', lw=1.6, label=f'rated f_{agent}{channel if case == 1 else ""}')
            if case == 1:
                ax.plot(t, (tr0.f_true[a] @ proj.T)[:, c], color='0.45', ls='--', lw=1.2,
                        label='identifiable (B^+ B f)')
            estimates = ('printed', 'verified') if case == 1 else (
                'decentralised', 'printed', 'verified')
            for v in estimates:
                wide = v == 'decentralised'       # under the printed run's estimate
                ax.plot(t, traces[v].f_hat[a, :, c], color=_COLOURS[v],
                        lw=3.0 if wide else 1.0, alpha=0.6 if wide else 1.0,
                        label=f'estimate, {_LABELS[v]}')
            _switch_lines(ax, case, t_end)
            name = (f'f_{agent}{channel}: agent {agent}, channel {channel}' if case == 1
                    else f'f_{agent}: machine {agent}')
            ax.set_title(name)
            ax.set_ylabel(_UNITS[case])
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        if case == 1:
            for k, (agent, channel) in enumerate(chans):
                a = tr0.agent_ids.index(agent)
                ax = fig.add_subplot(2, 2, 3 + k)
                f = tr0.f_true[a, :, channel - 1]
                for j in range(tr0.f_hat.shape[2]):
                    if j == channel - 1:
                        continue
                    line, = ax.plot(t, tr0.f_hat[a, :, j], lw=1.0,
                                    label=f'printed f_hat_{agent}{j + 1}')
                    ax.plot(t, traces['verified'].f_hat[a, :, j], lw=0.8, ls='-.',
                            color=line.get_color(), label=f'verified f_hat_{agent}{j + 1}')
                ax.plot(t, -0.25 * f, 'k--', lw=1.2, label=f'-0.25 f_{agent}{channel}')
                _switch_lines(ax, case, t_end)
                ax.set_title(f'agent {agent}: the other channels (no fault there)')
                ax.set_xlabel('t (s)')
                ax.set_ylabel(_UNITS[case])
                ax.grid(alpha=0.3)
                ax.legend(fontsize=6, ncol=2)
        else:
            fig.axes[-1].set_xlabel('t (s)')
    _figure(path, draw, size=(13, 8) if case == 1 else (11, 9))


def draw_states(case: int, traces: dict, agent_or_axis: int, path) -> None:
    """Figs. 5-7 (Case 1, one attitude axis) / 9-11 (Case 2, one machine)."""
    tr0 = traces['printed']
    t = tr0.t
    t_end = float(t[-1])
    names = _STATES[case]
    pairs = (('printed', 'decentralised'), ('verified', 'verified_decentralised'))

    def panel(ax, a, c, pair):
        for v, style in zip(pair, ('-', '--')):
            ax.plot(t, traces[v].x[a, :, c], color=_COLOURS[v], ls=style, lw=1.0,
                    label=_LABELS[v])
        _switch_lines(ax, case, t_end)
        ax.grid(alpha=0.3)

    def draw(fig):
        if case == 1:
            comps = (agent_or_axis, agent_or_axis + 3)
            n_agents = tr0.n_agents
            for a in range(n_agents):
                for k, (pair, c) in enumerate((p, c) for p in pairs for c in comps):
                    ax = fig.add_subplot(n_agents, 4, 4 * a + k + 1)
                    panel(ax, a, c, pair)
                    ax.set_title(f'agent {tr0.agent_ids[a]}: {names[c]}', fontsize=9)
                    if a == 0:
                        ax.legend(fontsize=6)
                    if a == n_agents - 1:
                        ax.set_xlabel('t (s)')
        else:
            a = tr0.agent_ids.index(agent_or_axis)
            for c in range(len(names)):
                for k, pair in enumerate(pairs):
                    ax = fig.add_subplot(len(names), 2, 2 * c + k + 1)
                    panel(ax, a, c, pair)
                    ax.set_title(f'machine {agent_or_axis}: {names[c]}', fontsize=9)
                    if c == 0:
                        ax.legend(fontsize=7)
                    if c == len(names) - 1:
                        ax.set_xlabel('t (s)')
    _figure(path, draw, size=(15, 8) if case == 1 else (12, 10))


def draw_coupling(traces: dict, box, path) -> None:
    """``d_i(t)`` of the printed and the verified run with the certified box."""
    def draw(fig):
        ax = fig.add_subplot(2, 1, 1)
        for v in ('printed', 'verified'):
            tr = traces[v]
            for a, agent in enumerate(tr.agent_ids):
                ax.plot(tr.t, tr.coupling[a], color=_COLOURS[v], lw=1.0,
                        ls=('-', '--', ':')[a % 3], label=f'd_{agent}, {_LABELS[v]}')
        if box is not None:
            ax.axhspan(box[0], box[1], color='tab:green', alpha=0.08,
                       label=f'certified box {list(box)} (verified design)')
            ax.axhline(box[0], color='tab:green', lw=0.8)
            ax.axhline(box[1], color='tab:green', lw=0.8)
        ax.set_ylabel('d_i(t)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3)
        for k, v in enumerate(('printed', 'verified')):
            ax = fig.add_subplot(2, 2, 3 + k)
            tr = traces[v]
            for a, agent in enumerate(tr.agent_ids):
                ax.plot(tr.t, tr.coupling[a], lw=1.0, label=f'd_{agent}')
            ax.set_title(f'{_LABELS[v]} (zoom)')
            ax.set_xlabel('t (s)')
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    _figure(path, draw, size=(12, 8))


# ----------------------------------------------------------------------- report
def _check_inputs(case, scenarios, traces, ros_traces):
    case = _check_case(case)
    missing = [v for v in VARIANTS if v not in scenarios or v not in traces]
    if missing:
        raise ValueError(f'missing variant(s) {", ".join(missing)}; need {", ".join(VARIANTS)}')
    ids = {v: tuple(traces[v].agent_ids) for v in VARIANTS}
    ids.update({f'ros {v}': tuple(tr.agent_ids) for v, tr in (ros_traces or {}).items()})
    if len(set(ids.values())) != 1:
        raise ValueError(f'traces of different agent sets: {ids}')
    unknown = sorted(set(ros_traces or {}) - set(VARIANTS))
    if unknown:
        raise ValueError(f'unknown ROS variant {unknown[0]!r}')
    for v in VARIANTS:
        if case_of(scenarios[v].name) != case:
            raise ValueError(f'scenario {scenarios[v].name!r} is not of case {case}')
    return case


def measure(case: int, scenarios: dict, traces: dict, zero_traces: dict | None = None,
            pb=None) -> dict:
    """
    Return every number of the report's tables (no figures, no solver).

    ``faults[variant]`` (:func:`fault_errors`), ``slopes[variant]``,
    ``states[(proposed, baseline)]`` (:func:`state_comparison`),
    ``attenuation[(variant, 'run' | 'zero')]`` (:func:`attenuation`, weights of the
    verified scenario's ``design:``), ``coupling[variant]`` (Case 2: :func:`d_box_check`
    against the verified box), ``common_mode[variant]`` (:func:`common_mode_gain`, with
    ``pb``).
    """
    design = scenarios['verified'].design
    B = scenarios['printed'].model.B
    t_end = float(traces['printed'].t[-1])
    smooth = windows(case, t_end)
    out = {'faults': {}, 'slopes': {}, 'states': {}, 'attenuation': {}, 'coupling': {},
           'common_mode': {}}
    if pb is not None:
        out['common_mode'] = {v: common_mode_gain(pb, scenarios[v]) for v in VARIANTS}
    for v in VARIANTS:
        out['faults'][v] = fault_errors(case, traces[v], B if case == 1 else None)
        out['slopes'][v] = projection_slopes(case, traces[v])
    for pair in (('printed', 'decentralised'), ('verified', 'verified_decentralised')):
        out['states'][pair] = state_comparison(traces[pair[0]], traces[pair[1]])
    for v in VARIANTS:
        out['attenuation'][(v, 'run')] = attenuation(traces[v], scenarios[v], design, smooth)
        if zero_traces and v in zero_traces:
            out['attenuation'][(v, 'zero')] = attenuation(zero_traces[v], scenarios[v],
                                                          design, smooth)
    box = ((scenarios['verified'].controller.gains_file or {}).get('meta') or {}).get('d_box')
    if case == 2 and box:
        for v in ('printed', 'verified'):
            out['coupling'][v] = d_box_check(traces[v], box)
    return out


def _window_label(w) -> str:
    return f'{w[0]:g}-{w[1]:g} s'


def _fault_table(case, data) -> list:
    wins = data['faults']['printed']['windows']
    head = '| run | channel | peak abs(f) | ' + ' | '.join(_window_label(w) for w in wins) + ' |'
    lines = ['### Fault-estimation RMSE per window (' + _UNITS[case] + ')', '',
             f'RMSE of f_hat - f over each window between the fault switches, the first '
             f'{SKIP:g} s after every switch (and after t = 0) left out; windows '
             '[s_k + 2 s, s_k+1), the last one closed.', '',
             head, '|' + '---|' * (3 + len(wins))]
    runs = ('printed', 'verified') if case == 1 else ('printed', 'decentralised', 'verified')
    for v in runs:
        for (agent, channel), item in data['faults'][v]['channels'].items():
            vals = ' | '.join(_fmt(x) for x in item['true'])
            lines.append(f'| {v} | agent {agent} ch {channel} | {_fmt(item["peak"])} | {vals} |')
    if case == 1:
        lines += ['', 'The same against the identifiable projection B^+ B f:', '',
                  head, '|' + '---|' * (3 + len(wins))]
        for v in runs:
            for (agent, channel), item in data['faults'][v]['channels'].items():
                vals = ' | '.join(_fmt(x) for x in item['projected'])
                lines.append(f'| {v} (vs B^+ B f) | agent {agent} ch {channel} '
                             f'| {_fmt(item["peak"])} | {vals} |')
    return lines


def _state_table(case, data) -> list:
    names = _STATES[case]
    lines = ['### States: proposed against the decentralised baseline', '',
             f'a_c(t) = max_i |x_ic(t)|. Peak = max_t a_c; settling = first time after which '
             f'a_c stays below the band {SETTLE_FRACTION:.0%} of the larger peak of the two '
             f'runs (`core/metrics.settling`; "never" = not within the run); tail = RMS of '
             f'a_c over the last quarter of the run.', '',
             '| runs | state | peak proposed | peak baseline | band | settling proposed (s) '
             '| settling baseline (s) | tail proposed | tail baseline | faster | smaller peak |',
             '|---|---|---|---|---|---|---|---|---|---|---|']
    for (prop, base), comp in data['states'].items():
        for r in comp:
            settle = ['never' if not math.isfinite(s) else f'{s:.2f}' for s in r['settling']]
            lines.append(
                f'| {prop} vs {base} | {names[r["component"]]} | {_fmt(r["peak"][0])} '
                f'| {_fmt(r["peak"][1])} | {_fmt(r["band"], ".3g")} | {settle[0]} '
                f'| {settle[1]} | {_fmt(r["tail_rms"][0])} | {_fmt(r["tail_rms"][1])} '
                f'| {"yes" if r["faster"] else "no"} | {"yes" if r["smaller_peak"] else "no"} |')
    return lines


def _attenuation_table(case, data, facts, dt) -> list:
    meta = facts.get('meta') or {}
    cert = facts.get('certificate')
    lines = ['### Achieved attenuation ||z||_2 / ||d||_2', '',
             "z_i = C_x x_i + C_e e_i with the weights of the verified scenario's `design:` "
             "(the paper's C_xc0, C_ecx, C_ecf; Case 1 C_ecf mapped onto f_r), e = [x - x_hat; "
             "f_r - f_hat_r] in the observer's fault coordinates (f_r = K_f^+ f, K_f = B^+ F), "
             f"d = f_r' by backward differences (f_r = 0 before t = 0), dt = {dt:g} s. Each "
             'jump of f (at t = 0 and at the switches) becomes a pulse of height Delta f / dt, '
             "so the whole-run ratio depends on dt (halving dt doubles the pulses' "
             '||d||_2^2); "smooth" is the ratio over the windows of the fault table only (no '
             'pulse inside; not a lower bound of the induced norm, since z in a window also '
             'answers to d before it). "From the origin" is the run with x_i(0) = '
             'x_hat_i(0) = 0 (Definition 2.1 needs zero initial conditions): its whole-run '
             'ratio is that of one admissible input, a lower bound of the induced norm (up '
             'to the sampling); '
             '"from x(0)" is the report\'s run (it includes the response to x(0)).',
             '',
             '| run | from x(0): whole | from x(0): smooth | from the origin: whole '
             '| from the origin: smooth |', '|---|---|---|---|---|']
    for v in VARIANTS:
        run, zero = data['attenuation'].get((v, 'run')), data['attenuation'].get((v, 'zero'))
        cells = [_fmt(r[k]) if r else 'n/a' for r in (run, zero)
                 for k in ('ratio', 'ratio_smooth')]
        lines.append(f'| {v} | ' + ' | '.join(cells) + ' |')
    root = math.sqrt(PAPER_GAMMA)
    common = data.get('common_mode') or {}
    if common:
        lines += ['', 'Common-mode gain (`common_mode_gain`): all agents with the same state, '
                  'observer error and d; the neighbour term and the interaction vanish, so '
                  'the network runs N copies of one decentralised agent and reaches its '
                  'gain; max over a frequency grid of sigma_max(G(jw)), a LOWER bound of '
                  'the induced norm, equal with and without the neighbour term.', '',
                  '| run | common-mode gain | at w (rad/s) |', '|---|---|---|']
        lines += [f'| {v} | {_fmt(g)} | {_fmt(w, ".3g")} |' for v, (g, w) in common.items()]
    lines += ['', '| bound | value |', '|---|---|',
              f'| certified gamma of the verified design (gains file meta) '
              f'| {_fmt(meta.get("gamma_certified"))} |',
              f'| the same gains without the neighbour term (K_g = 0) '
              f'| {_fmt(meta.get("gamma_baseline"))} |',
              '| certificate of the printed gains | '
              + ('not tried' if cert is None else
                 (f'{cert.gamma:.4g}' if cert.feasible else f'none ({cert.step.status})'))
              + ' |',
              f"| paper's gamma_c = {PAPER_GAMMA:g}, read as gamma (Definition 2.1) "
              f'| {PAPER_GAMMA:g} |',
              f"| paper's gamma_c read as gamma^2 (its LMIs print -gamma I, notes 3.1) "
              f'| {root:.3f} |']
    return lines


def _ros_rows(case, traces, ros_traces, ros_commands) -> list:
    if not ros_traces:
        return []
    lines = ['## ROS runs (one process per agent) against the offline engine', '',
             '| run | agent | RMS ||x|| offline | RMS ||x|| ROS | RMS ||x_ros - x_offline|| '
             '| max abs(x_ros - x_offline) (all agents) | ticks recorded |',
             '|---|---|---|---|---|---|---|']
    for v, ros in ros_traces.items():
        cmp_ = ros_comparison(traces[v], ros)
        for a, agent in enumerate(ros.agent_ids):
            lines.append(f'| {v} | {agent} | {_fmt(cmp_["rms_offline"][a])} '
                         f'| {_fmt(cmp_["rms_ros"][a])} | {_fmt(cmp_["rms_diff"][a])} '
                         f'| {_fmt(cmp_["max_abs"])} | {cmp_["ticks"]:.1%} |')
    lines += ['', '| run | channel | fault RMSE offline (all windows) | fault RMSE ROS |',
              '|---|---|---|---|']
    for v, ros in ros_traces.items():
        _, masks = _window_masks(case, traces[v])
        every = np.any(masks, axis=0)
        for agent, channel in FAULT_CHANNELS[case]:
            a, c = ros.agent_ids.index(agent), channel - 1
            off = _rms(traces[v].f_hat[a, every, c] - traces[v].f_true[a, every, c])
            k = min(len(every), ros.f_hat.shape[1])
            on = _rms(ros.f_hat[a, :k][every[:k], c] - ros.f_true[a, :k][every[:k], c])
            lines.append(f'| {v} | agent {agent} ch {channel} | {_fmt(off)} | {_fmt(on)} |')
        if case == 2 and ros.coupling is not None and traces[v].coupling is not None:
            k = min(traces[v].coupling.shape[1], ros.coupling.shape[1])
            gap = float(np.nanmax(np.abs(ros.coupling[:, :k] - traces[v].coupling[:, :k])))
            lines.append(f'| {v} | max abs(d_i ROS - d_i offline) | {gap:.3g} | |')
        phys = physics_counters(ros.meta['bag']) if ros.meta.get('bag') else {}
        if phys.get('used'):
            lines.append(f'| {v} | coupled true states used late (older than t_k) '
                         f'| | {phys["late"] / phys["used"]:.1%} of {phys["used"]} uses, '
                         f'max lag {phys["max_lag_ticks"]} ticks |')
    lines += [''] + [f'ROS run `{v}`: `{cmd}`' for v, cmd in (ros_commands or {}).items()]
    if case == 2:
        lines += ['', 'Over ROS the interaction xi_i uses the newest true state of each '
                  'coupled agent stamped <= t_k (`/agent_<j>/physics_state`); a late '
                  'process makes it use an older one, which the offline engine never '
                  'does: the main source of the ROS-offline difference in Case 2, largest '
                  'in the transients (the fault steps).']
    return lines


def write_report(case: int, out_dir, scenarios: dict, traces: dict,
                 zero_traces: dict | None = None, ros_traces: dict | None = None,
                 command: str = 'ft-formation reproduce', ros_commands: dict | None = None,
                 design: bool = True, solve: bool = False, certify: bool = True,
                 progress=None) -> Path:
    """
    Write ``report.md`` and the figures of one case into ``out_dir``.

    Parameters
    ----------
    case : int
        1 or 2.
    out_dir : path
        Output directory.
    scenarios, traces : dict
        Variant name to Scenario and to its offline Trace, every name of
        :data:`VARIANTS`.
    zero_traces : dict, optional
        Variant name to the run from the origin (:func:`zero_state_variant`), for the
        attenuation of Definition 2.1.
    ros_traces : dict, optional
        Variant name to a ROS run of the same scenario, compared with the offline one.
    command : str
        The command that reproduces the report.
    ros_commands : dict, optional
        Variant name to the command of its ROS run.
    design : bool
        Add the design section (:func:`design_section`).
    solve, certify : bool
        See :func:`design_section`.
    progress : callable, optional
        Called with a line of text.

    Returns
    -------
    pathlib.Path
        The report.

    Raises
    ------
    ValueError
        Unknown case, a missing variant, traces of different agent sets, a scenario of
        another case.

    """
    case = _check_inputs(case, scenarios, traces, ros_traces)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda line: None)
    pb = design_problem(scenarios['verified'])
    data = measure(case, scenarios, traces, zero_traces, pb)
    facts = {}
    design_lines = []
    if design:
        design_lines, facts = design_section(case, scenarios, traces, solve=solve,
                                             certify=certify, progress=say, pb=pb)
    else:
        facts = {'meta': ((scenarios['verified'].controller.gains_file or {}).get('meta')
                          or {})}
    say('figures')
    figs = []
    fault_fig = 'fig4_faults.png' if case == 1 else 'fig8_faults.png'
    draw_faults(case, scenarios, traces, out / fault_fig)
    if case == 1:
        state_figs = [(f'fig{5 + k}_{axis}.png', k)
                      for k, axis in enumerate(('yaw', 'pitch', 'roll'))]
    else:
        state_figs = [(f'fig{9 + k}_machine{agent}.png', agent)
                      for k, agent in enumerate(traces['printed'].agent_ids[:3])]
    for name, which in state_figs:
        draw_states(case, traces, which, out / name)
        figs.append(name)
    box = facts['meta'].get('d_box') if facts.get('meta') else None
    if case == 2:
        draw_coupling(traces, box, out / 'd_i.png')
    t_end = float(traces['printed'].t[-1])
    lines = [f'# Seed 004, {_TITLES[case]}', '',
             'Liu, Jiang, Patton, Zhang, "Hierarchical Structure-based Fault Estimation and '
             'Fault-tolerant Control for Multi-agent Systems", IEEE TCNS 2018, Sec. V, as '
             '`../shared/papers/notes_004.md` reads it. Every reading and choice is in the '
             'headers of the scenario files below.', '',
             '| variant | scenario | controller |', '|---|---|---|']
    for v in VARIANTS:
        sc = scenarios[v]
        lines.append(f'| {_LABELS[v]} | `{sc.name}` ({sc.file}) | {sc.controller.kind} |')
    lines += ['', f'Offline runs of {t_end:g} s at {1.0 / traces["printed"].dt:g} Hz; '
              f'report: `{command}`.', '',
              '## Claims of the paper against our numbers', '',
              'Verdict rules: a claim over several items (channels x windows, states) '
              '**holds** when every item meets the criterion, is met **partly** when some '
              'do, **does not hold** when none does. Tracking: window RMSE <= '
              f"{TRACK_TOL:.0%} of the channel's peak |f|. Convergence (Case 1): the "
              'proposed run settles earlier (table below). Amplitudes (Case 2, "several '
              f'states"): holds when at least 2 of the 4 states have a peak smaller by > '
              f'{PEAK_MARGIN:.0%}, partly with 1. LMIs: does not hold when a necessary '
              'condition is proven violated or the solver reports infeasibility. gamma, '
              f'judged for gamma = {PAPER_GAMMA:g} (Definition 2.1) and for '
              f'{math.sqrt(PAPER_GAMMA):.3f} (the printed -gamma I) separately: holds when a '
              'certificate gives a gamma at most that; does not hold when a lower bound of '
              'the induced norm exceeds it (the common-mode gain, or the achieved '
              'whole-run ratio from the origin; see the attenuation table) or when the '
              'certificate is exact (Case 1: no interaction, full-matrix bounded-real '
              'lemma) and its smallest gamma exceeds it; otherwise not shown.', '',
              '| claim | paper | ours | verdict | command |', '|---|---|---|---|---|']
    lines += claims_rows(case, data, facts, command)
    lines += ['', '## Metrics', '']
    lines += _fault_table(case, data)
    lines += ['']
    lines += _state_table(case, data)
    lines += ['']
    lines += _attenuation_table(case, data, facts, float(traces['printed'].dt))
    if case == 2 and data['coupling']:
        lines += ['', '### Adaptive coupling d_i(t)', '', '| check | result |', '|---|---|']
        for v, chk in data['coupling'].items():
            lines.append(f'| {v}: d_i(t) stayed in [{chk["box"][0]:g}, {chk["box"][1]:g}] '
                         f"(the verified design's certified box) "
                         f'| {"yes" if chk["inside"] else "**no**"} (min {chk["min"]:.6g}, '
                         f'max {chk["max"]:.6g}) |')
    lines += ['']
    lines += _ros_rows(case, traces, ros_traces, ros_commands)
    lines += [''] + design_lines
    lines += ['', '## Figures', '',
              f'![{fault_fig}]({fault_fig})', '']
    if case == 1:
        slopes = data['slopes']
        text = []
        for v in ('printed', 'verified'):
            for (agent, channel), ks in slopes[v].items():
                if ks is not None:
                    text.append(f'{v}, agent {agent}: f_hat_{agent}j ~ k_j f_{agent}{channel} '
                                f'with k = [{", ".join(f"{k:.3f}" for k in ks)}]')
        lines += ['*Fig. 4 analogue.* F = B has rank 3 (B 1_4 = 0: equal offsets on the four '
                  'motors do nothing), so only the projection B^+ B f is identifiable: the '
                  'estimate of f_12 tends to 0.75 f_12 and the other channels of agent 1 to '
                  '-0.25 f_12 (notes 6.3.1); B f_hat still follows B f, so the compensation '
                  'cancels the whole effect of the fault. The dashed grey curve is the '
                  'identifiable projection. Least-squares slopes over t >= 2 s: '
                  + '; '.join(text) + '.', '']
    else:
        lines += ['*Fig. 8 analogue.* f_i and its estimate by the UIO in the printed run '
                  '(hierarchical), the [15] baseline run (wide, mostly hidden under the '
                  "printed run's: the UIO's error dynamics do not depend on the control "
                  'law, only the interaction term differs) and the verified run.', '']
    lines += [f'![{f}]({f})' for f in figs]
    if case == 2:
        lines += ['', '![d_i.png](d_i.png)', '',
                  '*d_i(t)* of the printed and the verified run; the shaded band is the box '
                  'the verified certificate covers.']
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    say(f'wrote {path}')
    return path


# -------------------------------------------------------------------- reproduce
def parse_bags(spec: str | None, given_variant: str) -> dict:
    """
    Parse ``--bag``: ``PATH`` (of the given scenario) or ``variant=PATH,variant=PATH``.

    Raises
    ------
    ValueError
        Unknown variant or a variant given twice.

    """
    out = {}
    for item in [s for s in (spec or '').split(',') if s.strip()]:
        name, sep, path = item.partition('=')
        variant, path = (name.strip(), path) if sep else (given_variant, name)
        if variant not in VARIANTS:
            raise ValueError(f'unknown variant {variant!r}; expected one of '
                             f'{", ".join(VARIANTS)}')
        if variant in out:
            raise ValueError(f'variant {variant!r} given twice')
        out[variant] = path.strip()
    return out


def reproduce(scenario_path, out=None, bags: str | None = None,
              duration: float | None = None, design: bool = True, solve: bool = False,
              certify: bool = True, progress=print, command: str | None = None) -> Path:
    """
    Run the four variants of the case of ``scenario_path`` and write its report.

    Parameters
    ----------
    scenario_path : path
        Any case scenario ``case<k>_*.yaml``; the variants are read from its directory.
    out : path, optional
        Output directory (default ``runs/liu2018/case<k>``).
    bags : str, optional
        ``--bag`` (:func:`parse_bags`): ROS bags of the variants, compared with the engine.
    duration : float, optional
        Override of the run length (s).
    design, solve, certify : bool
        See :func:`write_report`.
    progress : callable
        Line printer.
    command : str, optional
        The command that reproduces the report (written into it).

    Returns
    -------
    pathlib.Path
        The report.

    Raises
    ------
    ConfigError
        A scenario not named ``liu2018_case<k>_<variant>``, a bad ``--bag``, a bad
        scenario file.

    """
    from ft_formation.core.errors import ConfigError
    from ft_formation.core.scenario import load_scenario
    from ft_formation.report.bag import trace_from_bag
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)
        given = load_scenario(scenario_path)
    try:
        case = case_of(given.name)
        variant = variant_of(given.name)
    except ValueError as exc:
        raise ConfigError('name', str(exc), str(scenario_path)) from None
    try:
        bag_paths = parse_bags(bags, variant)
    except ValueError as exc:
        raise ConfigError('--bag', str(exc), str(scenario_path)) from None
    scenarios = case_scenarios(case, Path(scenario_path).parent, duration)
    traces = run_variants(scenarios, progress)
    zero = run_variants({v: zero_state_variant(s) for v, s in scenarios.items()},
                        lambda line: progress(f'{line} from the origin'))
    ros = {}
    for v, path in bag_paths.items():
        sc = scenarios[v]
        n_ticks = int(round(sc.duration / sc.dt)) + 1
        progress(f'{sc.name}: reading the ROS bag {path}')
        ros[v] = trace_from_bag(path, sc.name, range(1, sc.n_agents + 1), sc.model.n,
                                sc.model.q, sc.dt, n_ticks)
    command = command or f'ft-formation reproduce {scenario_path}'
    ros_commands = {v: f'scripts/run_formation.sh --scenario {scenarios[v].file}'
                    + (f' --duration {duration:g}' if duration else '') for v in ros}
    target = Path(out or f'runs/liu2018/case{case}')
    return write_report(case, target, scenarios, traces, zero_traces=zero, ros_traces=ros,
                        command=command, ros_commands=ros_commands, design=design,
                        solve=solve, certify=certify, progress=progress)
