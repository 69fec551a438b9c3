"""
Figures of the li2025 reports, one per group of the paper's figures.

``states.png`` (Figs. 4-9: every agent's states against the leader's), ``errors.png``
(Figs. 10-15, 18, 19: the errors on all six components, one row per variant),
``space.png`` (Fig. 17: the team in 3-D; Fig. 16: the attitude and attitude-rate errors) and
``actuators.png`` (the redundant cases: each actuator's command against its ``rho``).

References
----------
Li, Li, Zhu, Zhang, Guo, J. Mar. Sci. Eng. 2025, 13(5), 878 (seed 002): Sec. 4, Figs.
4-19.

"""

from __future__ import annotations

from pathlib import Path

from ft_formation.report.plot import save_figure
from ft_formation.studies.li2025.metrics import errors, ONSET
import numpy as np

__all__ = ['figure_actuators', 'figure_errors', 'figure_space', 'figure_states']


def figure_actuators(scenario, trace, out: Path) -> str | None:
    """Per-actuator command of a redundant agent against its rho (bank 1 faulted)."""
    from ft_formation.core.faults import ActuatorFaults, fault_from_spec
    agent = 2      # 0-based row: UAV2 (agent 3), rho_1 = sin^2 t, rho_3 = 1/(2t)
    q = scenario.agent_type(agent).model.q
    if q < 6:
        return None
    faults = ActuatorFaults(q, [fault_from_spec(s, q)[1:] for s in scenario.faults
                                if int(s['agent']) == agent + 1])
    t = np.asarray(trace.t)
    rho = np.array([faults.known_loss(tk) for tk in t])
    u = np.asarray(trace.u_cmd[agent], dtype=float)
    eps = 1e-3
    window = t >= ONSET - 1.0
    total = u[:, 0] + u[:, 3]
    usable = (t >= ONSET) & (np.abs(total) > 1e-6)
    share = np.where(usable, u[:, 0] / np.where(usable, total, 1.0), np.nan)

    def draw(fig):
        left, right = fig.subplots(1, 2)
        left.plot(t[window], u[window, 0], label='actuator 1 (bank 1, rho_1 = sin^2 t)')
        left.plot(t[window], u[window, 3], label='actuator 4 (bank 2, healthy)')
        left.axvline(ONSET, color='k', ls=':', lw=0.8)
        left.set_xlabel('t (s)')
        left.set_ylabel('command, x axis')
        left.legend(fontsize=8)
        grid = np.linspace(0.0, 1.0, 101)
        right.plot(rho[usable, 0], share[usable], '.', ms=3, label='ours: u_1 / (u_1 + u_4)')
        right.plot(grid, (1 + eps - grid) / (2 + 2 * eps - grid), 'k-', lw=0.8,
                   label='(1 + eps - rho) / (2 + 2 eps - rho)')
        right.set_xlabel('rho_1')
        right.set_ylabel('share of the x command on actuator 1')
        right.legend(fontsize=8)
        fig.suptitle('UAV2 (agent 3), two actuators per axis: the allocation moves effort '
                     'off the failing one')

    path = out / 'actuators.png'
    save_figure(path, draw, size=(12, 5))
    return path.name


_AXES = ('x', 'y', 'z', 'vx', 'vy', 'vz')


def _figure_grid(traces: dict, out: Path, name: str, series, title) -> str:
    """One row per variant, one column per component: ``series(scenario, trace, comp)``."""
    names = list(traces)

    def draw(fig):
        axes = fig.subplots(len(names), len(_AXES), sharex=True, squeeze=False)
        for row, variant in enumerate(names):
            sc, trace = traces[variant]
            for col, comp in enumerate(_AXES):
                ax = axes[row][col]
                for values, style in series(sc, trace, comp):
                    ax.plot(trace.t, values, **{'lw': 0.8, **style})
                ax.axvline(ONSET, color='k', ls=':', lw=0.8)
                ax.set_title(title(variant, comp), fontsize=9)
        fig.supxlabel('t (s)')

    path = out / name
    save_figure(path, draw, size=(18, 3 * len(names)))
    return path.name


def figure_errors(traces: dict, out: Path) -> str:
    """Position and velocity errors of every variant (Figs. 10-15, 18, 19 in one)."""
    def series(sc, trace, comp):
        return [(errors(sc, trace)[comp][1:].T, {})]
    return _figure_grid(traces, out, 'errors.png', series,
                        lambda variant, comp: f'{variant}: e_{comp}')


def figure_states(traces: dict, out: Path) -> str:
    """Every agent's states and the leader's (dashed) per variant (Figs. 4-9)."""
    def series(sc, trace, comp):
        c = list(sc.space.components).index(comp)
        x = np.asarray(trace.formation_x)[:, :, c]
        lead = sc.space.leader
        rows = [(x[a], {}) for a in range(sc.n_agents) if a != lead]
        return rows + [(x[lead], {'color': 'k', 'ls': '--', 'lw': 1.2})]
    return _figure_grid(traces, out, 'states.png', series,
                        lambda variant, comp: f'{variant}: {comp} (leader dashed)')


def figure_space(scenario, trace, out: Path) -> str:
    """Draw the team in 3-D (Fig. 17) and the UAVs' and UUVs' attitude errors (Fig. 16)."""
    space = list(scenario.space.components)
    x = np.asarray(trace.formation_x)
    kinds = [scenario.agent_type(a).name for a in range(scenario.n_agents)]
    colours = {'leader': 'k', 'uav': 'tab:blue', 'usv': 'tab:green', 'uuv': 'tab:red'}
    err = np.asarray(trace.error)

    def draw(fig):
        ax = fig.add_subplot(1, 3, 1, projection='3d')
        for a, kind in enumerate(kinds):
            z = x[a, :, space.index('z')]
            z = np.zeros_like(z) if not np.isfinite(z).any() else np.nan_to_num(z)
            ax.plot(x[a, :, space.index('x')], x[a, :, space.index('y')], z,
                    color=colours.get(kind, 'grey'), lw=0.8, label=kind if kind not in
                    kinds[:a] else None)
        ax.set_xlabel('x')
        ax.set_ylabel('y')
        ax.set_zlabel('z')
        ax.legend(fontsize=8)
        # Fig. 16: attitude (a = g angle) and attitude-rate (j = g rate) errors
        for col, (entries, label) in enumerate(((('ax', 'ay', 'az'), 'attitude error a = g '
                                                 'angle'),
                                                (('jx', 'jy', 'jz'), 'attitude-rate error '
                                                 'j = g rate'))):
            ax2 = fig.add_subplot(1, 3, col + 2)
            for a, kind in enumerate(kinds):
                if kind in ('uav', 'uuv'):
                    for comp, style in zip(entries, ('-', '--', ':')):
                        ax2.plot(trace.t, err[a, :, space.index(comp)], style, lw=0.7,
                                 color=colours[kind])
            ax2.axvline(ONSET, color='k', ls=':', lw=0.8)
            ax2.set_xlabel('t (s)')
            ax2.set_ylabel(f'{label} (solid x, dashed y, dotted z)')
        fig.suptitle('the team in space (Fig. 17) and the attitude and rate errors (Fig. 16)')

    path = out / 'space.png'
    save_figure(path, draw, size=(18, 6))
    return path.name
