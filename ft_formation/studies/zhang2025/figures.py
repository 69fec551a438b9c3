"""
Figures of the zhang2025 report, one per group of the paper's figures.

``tracking.png`` (Figs. 3-5: P_i against P_id per axis, the fixed law),
``velocities.png`` (Fig. 6: v_i against the leader's v_0 per axis), ``erratum.png`` (Z
error, printed against fixed), ``a_hat.png`` (Fig. 7), ``disturbance.png`` (Fig. 8: d
and K_1d x_hat_4 per axis), ``inputs.png`` (Fig. 9: u_z against g a_i), ``space.png``
(Fig. 10: the leader's and the followers' paths in 3-D) and ``ablations.png`` (Figs.
11-12: Z velocity and position errors without ESO, without RBFNN).

References
----------
Zhang et al., Drones 2025, 9(9), 630 (seed 003), Sec. 5, Figs. 3-12.

"""

from __future__ import annotations

from pathlib import Path

from ft_formation.report.plot import save_figure
import numpy as np

__all__ = ['draw_figures']

POS = (0, 2, 4)
VEL = (1, 3, 5)
#: Seconds of start-up transient left out of the disturbance figure's scale.
START_TRANSIENT = 3.0
TRUE_A = (2.0, 1.25, 2.5)
COLOURS = ('tab:blue', 'tab:orange', 'tab:green')


def _followers(scenario, trace):
    return [a for a in range(trace.n_agents) if a != scenario.space.leader]


def _per_axis(fig, scenario, trace, entries, unit, title, desired):
    """One panel per axis: each follower's state entry (solid) and ``desired`` (dashed)."""
    for axis, name in enumerate('XYZ'):
        ax = fig.add_subplot(3, 1, axis + 1)
        c = entries[axis]
        for k, a in enumerate(_followers(scenario, trace)):
            ax.plot(trace.t, trace.x[a][:, c], color=COLOURS[k], label=f'follower {k + 1}')
            ax.plot(trace.t, desired(a, c), color=COLOURS[k], ls='--', lw=0.8)
        ax.set_ylabel(unit.format(name))
        ax.grid(alpha=0.3)
    ax.set_xlabel('t (s)')
    fig.axes[0].legend(loc='best', fontsize=8)
    fig.axes[0].set_title(title)


def _tracking(fig, scenario, trace):
    leader = scenario.space.leader
    _per_axis(fig, scenario, trace, POS, '{} (m)', 'fixed law: P_i (solid) and P_id (dashed)',
              lambda a, c: trace.x[leader][:, c] + trace.h[a][:, c])


def _velocities(fig, scenario, trace):
    leader = scenario.space.leader
    _per_axis(fig, scenario, trace, VEL, 'v_{} (m/s)',
              "fixed law: follower velocities (solid) and the leader's (dashed)",
              lambda a, c: trace.x[leader][:, c])


def _disturbance(fig, scenario, trace):
    d = 0.1 * np.sin(trace.t)
    rows = _followers(scenario, trace)
    after = trace.t >= START_TRANSIENT
    for axis, name in enumerate('xyz'):
        ax = fig.add_subplot(3, 1, axis + 1)
        ax.plot(trace.t, d, color='black', lw=1.2, label='d = 0.1 sin t')
        for k, a in enumerate(rows):
            ax.plot(trace.t, trace.f_hat[a][:, axis], color=COLOURS[k], lw=0.8,
                    label=f'K_1d x_hat_4, follower {k + 1}')
        if after.any():     # the start-up transient (tens of m/s^2) would hide the rest
            shown = np.concatenate([d[after]] + [trace.f_hat[a][after, axis] for a in rows])
            lo, hi = float(np.nanmin(shown)), float(np.nanmax(shown))
            pad = 0.1 * max(hi - lo, 0.1)
            ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(f'{name} (m/s^2)')
        ax.grid(alpha=0.3)
    ax.set_xlabel('t (s)')
    fig.axes[0].legend(loc='best', fontsize=7, ncol=2)
    fig.axes[0].set_title('fixed law: disturbance d and its estimate K_1d x_hat_4 (scale of '
                          f't >= {START_TRANSIENT:g} s)')


def _space(fig, scenario, trace):
    ax = fig.add_subplot(1, 1, 1, projection='3d')
    leader = scenario.space.leader
    px, py, pz = (trace.x[leader][:, c] for c in POS)
    ax.plot(px, py, pz, color='black', ls='--', lw=1.0, label='leader P_0d')
    for k, a in enumerate(_followers(scenario, trace)):
        xs, ys, zs = (trace.x[a][:, c] for c in POS)
        ax.plot(xs, ys, zs, color=COLOURS[k], lw=1.0, label=f'follower {k + 1}')
        ax.scatter([xs[0]], [ys[0]], [zs[0]], color=COLOURS[k], marker='o', s=12)
    ax.set_xlabel('X (m)')
    ax.set_ylabel('Y (m)')
    ax.set_zlabel('Z (m)')
    ax.set_title('fixed law: paths in 3-D (dots: starts)')
    ax.legend(loc='best', fontsize=8)


def _per_follower(fig, runs, series, ylabel, title, targets=None):
    ax = fig.add_subplot(1, 1, 1)
    styles = ('-', '--', ':')
    for s, (variant, (scenario, trace)) in enumerate(runs.items()):
        for k, a in enumerate(_followers(scenario, trace)):
            ax.plot(trace.t, series(trace, a), color=COLOURS[k], ls=styles[s % 3],
                    label=f'{variant}, follower {k + 1}')
    if targets is not None:
        for k, value in enumerate(targets):
            ax.axhline(value, color=COLOURS[k], lw=0.6, alpha=0.6)
    ax.set_xlabel('t (s)')
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=7, ncol=2)


def _pick(runs, names):
    return {v: runs[v] for v in names if v in runs}


def draw_figures(runs: dict, out: Path) -> list[str]:
    """Draw the figures of the variants present in ``runs``; return their file names."""
    out = Path(out)
    drawn = []
    if 'fixed' in runs:
        save_figure(out / 'tracking.png', lambda fig: _tracking(fig, *runs['fixed']),
                    size=(10, 8))
        save_figure(out / 'velocities.png', lambda fig: _velocities(fig, *runs['fixed']),
                    size=(10, 8))
        save_figure(out / 'space.png', lambda fig: _space(fig, *runs['fixed']), size=(8, 7))
        drawn += ['tracking.png', 'velocities.png', 'space.png']
    ez = lambda tr, a: tr.error[a][:, 4]  # noqa: E731
    chosen = _pick(runs, ('fixed', 'printed'))
    if chosen:
        save_figure(out / 'erratum.png', lambda fig: _per_follower(
            fig, chosen, ez, 'Z - Z_d (m)', 'Z error: fixed (solid) against printed (dashed)'),
            size=(10, 5))
        drawn.append('erratum.png')
    chosen = _pick(runs, ('fixed', 'printed', 'without_eso'))
    if chosen:
        save_figure(out / 'a_hat.png', lambda fig: _per_follower(
            fig, chosen, lambda tr, a: tr.coupling[a], 'a_hat', 'a_hat_i (lines: a_i)',
            TRUE_A), size=(10, 5))
        drawn.append('a_hat.png')
    chosen = _pick(runs, ('fixed',))
    if chosen:
        save_figure(out / 'disturbance.png', lambda fig: _disturbance(fig, *runs['fixed']),
                    size=(10, 8))
        save_figure(out / 'inputs.png', lambda fig: _per_follower(
            fig, chosen, lambda tr, a: tr.u_cmd[a][:, 2], 'u_z (m/s^2)',
            'u_z (lines: g a_i)', tuple(9.8 * a for a in TRUE_A)), size=(10, 5))
        drawn += ['disturbance.png', 'inputs.png']
    chosen = _pick(runs, ('fixed', 'without_eso', 'without_rbfnn'))
    if len(chosen) > 1:
        def ablations(fig):
            for row, (entry, label) in enumerate(((5, 'w - w_d (m/s)'), (4, 'Z - Z_d (m)'))):
                ax = fig.add_subplot(2, 1, row + 1)
                for s, (variant, (scenario, trace)) in enumerate(chosen.items()):
                    for k, a in enumerate(_followers(scenario, trace)):
                        ax.plot(trace.t, trace.error[a][:, entry], color=COLOURS[k],
                                ls=('-', '--', ':')[s], label=f'{variant} {k + 1}')
                ax.set_ylabel(label)
                ax.grid(alpha=0.3)
            fig.axes[0].legend(loc='best', fontsize=7, ncol=3)
            fig.axes[-1].set_xlabel('t (s)')
        save_figure(out / 'ablations.png', ablations, size=(10, 7))
        drawn.append('ablations.png')
    return drawn
