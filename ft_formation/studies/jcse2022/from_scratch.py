"""
The study's design from scratch, beside the design started from the sign-fixed gains.

Both designs are the delay-dependent descriptor/Jensen iteration of
``design/delay_dependent_lmi.py`` at ``d = 2``; they differ in where it starts. The
*designed* variant starts from the paper's gains with their signs fixed (``start:
type_gains``). The one here starts from the plant alone (``start: spectral_search``): a
static output injection of least spectral abscissa (``design/delay_static_start.py``),
so no printed gain enters it. Its gains are ``gains/from_scratch.yaml``, made by
``ft-formation design scenarios/design_delay_dependent.yaml --start spectral_search
--out gains/from_scratch.yaml`` (not re-run by the report: a minute of LMI solves).

The report runs the case's designed scenario once more with these gains (written to the
report's directory as a scenario of its own) and puts the two designs side by side:
certified levels, rightmost roots, and the case's metrics.

References
----------
Seed 001 (J. Control Sci. Eng. 2022, NSFC 61973278): Theorems 1-2 (the levels
``delta_1``, ``gamma_1``), Sec. 5 (the example).

"""

from __future__ import annotations

from pathlib import Path

import yaml

__all__ = ['FROM_SCRATCH_GAINS', 'scratch_scenario', 'scratch_section']

#: Gains of the design from scratch (see the module docstring for the command).
FROM_SCRATCH_GAINS = Path(__file__).resolve().parent / 'gains' / 'from_scratch.yaml'
#: The command that makes them, from the study's directory.
COMMAND = ('ft-formation design ft_formation/studies/jcse2022/scenarios/'
           'design_delay_dependent.yaml --start spectral_search --out '
           'ft_formation/studies/jcse2022/gains/from_scratch.yaml')


def scratch_scenario(designed_path, out: Path, gains: Path = FROM_SCRATCH_GAINS) -> Path:
    """Write the designed scenario with the followers' gains from ``gains``; return it."""
    data = yaml.safe_load(Path(designed_path).read_text())
    follower = data['agents']['types']['follower']
    follower['observer']['file'] = str(gains)
    follower['controller']['gains'] = {'file': str(gains)}
    data['name'] = f'{data["name"]}_from_scratch'
    data['description'] = f'{data.get("description", "")} Gains designed from scratch.'
    path = Path(out) / f'{data["name"]}.yaml'
    path.write_text(f'# {data["name"]}: {Path(designed_path).name} with the followers\' '
                    f'gains of {gains} (written by the jcse2022 report)\n'
                    + yaml.safe_dump(data, sort_keys=False))
    return path


def _record(path: Path) -> dict:
    from ft_formation.core.gains_file import read_gains_file
    return read_gains_file(path, accept=('dynamic_compensation_ftc',)).meta


def scratch_section(designed_path, out: Path, duration, designed_row: dict,
                    designed_roots: dict, designed_meta: dict | None, progress=print,
                    gains: Path = FROM_SCRATCH_GAINS) -> list[str]:
    """
    Return the report lines comparing the design from scratch with the designed variant.

    ``designed_row`` and ``designed_roots`` are the designed variant's metrics
    (``case_metrics``) and roots (``loop_roots``); ``designed_meta`` its gains file's
    record (None if missing).
    """
    from ft_formation.core.scenario import load_scenario
    from ft_formation.studies.jcse2022.report import _fmt, _run, case_metrics, loop_roots
    text = ['', '## Designed from scratch (no printed gain enters the design)', '',
            f'Made by `{COMMAND}`: the same iteration, started from a static output '
            'injection of least spectral abscissa at d = 2 (design/delay_static_start.py) '
            'instead of the sign-fixed gains.', '']
    try:
        meta = _record(gains)
        path = scratch_scenario(designed_path, out, gains)
        scenario = load_scenario(path)
    except Exception as exc:       # a missing/corrupt file is reported, not fatal
        return text + [f'(no gains designed from scratch: {exc})']
    progress(f'{scenario.name}: offline run')
    row = case_metrics(_run(scenario, duration))
    roots = loop_roots(scenario)
    start = meta.get('start_gains', {})
    text += [f'- start: observer D_f = {start.get("observer", {}).get("D")}, FTC D_k = '
             f'{start.get("FTC", {}).get("D")} (compensator states decoupled, A = -I)',
             f'- level per iteration: {_fmt(meta["history"])}', '',
             '| | designed from the sign-fixed gains | designed from scratch |',
             '|---|---|---|']

    def level(m, name):
        return 'n/a' if not m else f'{m["level"][name]:.4g}'
    text += [f'| certified level, observer (asked delta_1 = {meta["delta1"]:g}) | '
             f'{level(designed_meta, "observer")} | {level(meta, "observer")} |',
             f'| certified level, FTC (asked gamma_1 = {meta["gamma1"]:g}) | '
             f'{level(designed_meta, "FTC")} | {level(meta, "FTC")} |']
    for name in ('observer error (14)', 'FTC closed loop (36)'):
        text.append(f'| rightmost root, {name} | {_fmt(designed_roots[name])} | '
                    f'{_fmt(roots[name])} |')
    if 'stopped' in row or 'stopped' in designed_row:
        return text + [f'| run | {designed_row.get("stopped", "ran")} | '
                       f'{row.get("stopped", "ran")} |']
    for key, what in (('settling_s', 'settling of fhat after 10 s (s)'),
                      ('steady_ef', 'steady max abs(f - fhat)'),
                      ('rms_ef', 'RMS of e_f on [10, 100] s'),
                      ('false_alarm', 'max abs(fhat), healthy followers')):
        text.append(f'| {what} | {_fmt(designed_row[key])} | {_fmt(row[key])} |')
    text.append(f'| tracking RMS on [10, 100] s | {designed_row["track_rms"]:.4g} | '
                f'{row["track_rms"]:.4g} |')
    ratio = max(row['rms_ef'].values()) / max(designed_row['rms_ef'].values())
    asked = (('observer', 'delta1'), ('FTC', 'gamma1'))
    meets = all(meta['level'][k] <= meta[v] for k, v in asked)
    text += ['', f'The design from scratch {"meets" if meets else "does NOT meet"} the '
             f"paper's levels and estimates the faults with {ratio:.2g} times the RMS "
             'error of the design from the sign-fixed gains. The levels do not rank '
             'estimators: fhat is strictly proper in f, so e_f = f - fhat tends to f at '
             'high frequency and ||z|| / ||w|| >= 1 for every observer of this loop; a '
             'level below delta_1 = 2.5 says little about how closely fhat follows a '
             'constant fault. The printed observer reaches its accuracy with a fast '
             'compensator (A_f eigenvalues near -98), which an iteration capped at its '
             "start's largest entry cannot grow into from a static start."]
    return text
