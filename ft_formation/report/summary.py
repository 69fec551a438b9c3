"""Write a run's summary (``summary.json``) and overview figure (``formation.png``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ft_formation.core import metrics
from ft_formation.report.plot import plot_run

SUMMARY_FILE = 'summary.json'
FIGURE_FILE = 'formation.png'


def write_summary(trace, out_dir, tau=None, extra: dict | None = None,
                  window=None, tau_max: float | None = None,
                  settle_band: float | None = None) -> dict:
    """
    Write ``out_dir/summary.json`` and ``out_dir/formation.png`` of a run.

    Parameters
    ----------
    trace : Trace
        The run.
    out_dir : str or Path
        Output directory (created if missing).
    tau : callable, optional
        Artificial delay ``tau(stamp)`` for the delay check (see
        :func:`ft_formation.core.metrics.link_delays`).
    tau_max : float, optional
        The delay bound (upper check, stale use), ``metrics.link_bounds``.
    settle_band : float, optional
        Settling band (``metrics.summarize``).
    extra : dict, optional
        More entries for the summary (e.g. topic counts, the bag path); they are made
        JSON-serialisable and override computed keys of the same name.
    window : tuple of float, optional
        RMS window ``(t0, t1)``; default the last 25 % of the run.

    Returns
    -------
    dict
        The summary as written, with ``files`` naming the two outputs. When drawing the
        figure fails, the summary is still written and ``files['figure_error']`` says why.

    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = metrics.summarize(trace, tau=tau, window=window, tau_max=tau_max,
                                settle_band=settle_band)
    if extra:
        summary.update(metrics.jsonable(extra))
    figure = out / FIGURE_FILE
    files = {'summary': str(out / SUMMARY_FILE), 'figure': str(figure)}
    try:
        plot_run(trace, figure)
    except Exception as exc:  # noqa: BLE001 - a figure must never cost the summary
        files['figure'] = None
        files['figure_error'] = f'{type(exc).__name__}: {exc}'
    summary['files'] = files
    tmp = out / (SUMMARY_FILE + '.tmp')
    tmp.write_text(json.dumps(summary, indent=2, allow_nan=False) + '\n', encoding='utf-8')
    tmp.replace(out / SUMMARY_FILE)
    return summary


def _fmt(value, spec: str = '.4g', unit: str = '') -> str:
    """Format a number of the summary (None / NaN as 'n/a')."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    if isinstance(value, bool):
        return 'yes' if value else 'NO'
    return f'{value:{spec}}{unit}'


def _pct(value) -> str:
    """Format a share as a percentage (None as 'n/a')."""
    return _fmt(None if value is None else 100.0 * value, '.1f', ' %')


def format_headline(summary: dict) -> str:
    """
    Return the headline of a summary as a few lines for the terminal.

    Parameters
    ----------
    summary : dict
        As returned by :func:`write_summary` or ``metrics.summarize``.

    Returns
    -------
    str
        Lines without a trailing newline.

    """
    head = summary.get('headline') or {}
    window = summary.get('window') or [None, None]
    lines = [
        f'run {summary.get("name", "?")}: agents {summary.get("agent_ids", [])}',
        f'  formation error RMS (t in [{_fmt(window[0], ".2f")}, '
        f'{_fmt(window[1], ".2f")}] s): {_fmt(head.get("formation_rms"))}',
        f'  settling time: {_fmt(head.get("settling_time"), ".3g", " s")}; slowest recovery '
        f'after a fault (90 %): {_fmt(head.get("recovery_time_max"), ".3g", " s")}',
        f'  max fault-estimation RMS: {_fmt(head.get("fault_rms_max"))}',
        f'  links: loss {_pct(head.get("loss_rate"))}, superseded '
        f'{_pct(head.get("superseded_fraction"))}, expired {_pct(head.get("expired_fraction"))}'
        f', in use beyond tau_bar + dt {_pct(head.get("stale_fraction"))}',
        f'  topology switches: {_fmt(head.get("switches"), "d")}',
    ]
    if head.get('delay_ok') is not None:
        lines.append('  every delivered delay within [tau(stamp), tau_bar + dt]: '
                     f'{_fmt(head["delay_ok"])}')
    timing = summary.get('timing') or {}
    if timing.get('fell_behind') is not None:
        state = 'FELL BEHIND' if timing['fell_behind'] else 'kept'
        lines.append(f'  real time: {state} (ticks late {_pct(timing.get("late_fraction"))}, '
                     f'worst {_fmt(timing.get("worst_lateness_s"), ".3g", " s")}, bursts '
                     f'of up to {_fmt(timing.get("burst_max"), ".0f")} ticks)')
    exchange = timing.get('exchange_lag') or {}
    if exchange.get('p99_s') is not None:
        lines.append(f'  neighbour exchange lag (worst agent): p50 '
                     f'{_fmt(exchange.get("p50_s"), ".3g", " s")}, p99 '
                     f'{_fmt(exchange.get("p99_s"), ".3g", " s")}')
    recorder = summary.get('recorder') or {}
    lag = (recorder.get('lag') or {}).get('telemetry') or {}
    if lag.get('messages'):
        missing = recorder.get('last_tick_missing') or []
        lines.append(f'  recorder: telemetry lag p50 {_fmt(lag.get("p50_s"), ".3g", " s")}, '
                     f'p99 {_fmt(lag.get("p99_s"), ".3g", " s")}; '
                     + (f'LAST TICK MISSING for agents {missing}' if missing
                        else "every agent's last tick recorded"))
    return '\n'.join(lines)
