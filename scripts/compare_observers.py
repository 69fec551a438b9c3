#!/usr/bin/env python3
"""
Compare the ESO (params/default.yaml) with seed 004's UIO (params/default_uio.yaml).

A thin wrapper over :func:`ft_formation.report.observers.build_report`: both scenarios
are run offline (or, with ``--bags``, read from two ROS runs' bags, e.g. ``runs/default/bag``
and ``runs/default_uio/bag`` of ``scripts/run_formation.sh --scenario params/default.yaml``
and ``--scenario params/default_uio.yaml``), and ``observers.md`` with its figures
``observers_faults.png`` (f and both f_hat per faulted agent and channel) and
``observers_formation_error.png`` (team formation error) is written to ``--out`` (default
``runs/compare_observers``). The report's verdict and table are printed.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import warnings

from ft_formation.report import observers

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    """Build the observer report; return the exit code (2 on bad input)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', default=str(ROOT / 'runs' / 'compare_observers'),
                        help='output directory (default runs/compare_observers)')
    parser.add_argument('--duration', type=float, default=None,
                        help="offline: override the scenarios' duration (s); with --bags: "
                             'the duration the ROS runs had')
    parser.add_argument('--bags', nargs=2, metavar=('ESO_BAG', 'UIO_BAG'),
                        help='build the report from two ROS runs instead of offline runs')
    parser.add_argument('--eso', default=str(ROOT / 'params' / 'default.yaml'),
                        help='ESO scenario (default params/default.yaml)')
    parser.add_argument('--uio', default=str(ROOT / 'params' / 'default_uio.yaml'),
                        help='UIO scenario (default params/default_uio.yaml)')
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', UserWarning)  # fallbacks are in the report
            result = observers.build_report(args.eso, args.uio, args.out,
                                            duration=args.duration, bags=args.bags,
                                            progress=print)
    except (ValueError, FileNotFoundError) as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    text = result['files']['report'].read_text(encoding='utf-8')
    start = text.index('## Which observer is better')
    print(text[start:text.index('## Observer design') if '## Observer design' in text
               else text.index('## Figures')].rstrip())
    print('wrote ' + ', '.join(str(p) for p in result['files'].values()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
