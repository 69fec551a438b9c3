#!/usr/bin/env bash
# Reproduce seed 004's two cases (Liu et al., IEEE TCNS 2018, Sec. V). For each case the
# printed-gain and the verified scenario run over ROS (one process per agent,
# scripts/run_formation.sh), then `ft-formation reproduce` runs the four variants
# offline (printed, ref. [15]'s decentralised baseline, verified, verified without the
# neighbour term), compares them with the two bags and writes the report (Markdown + PNG:
# Figs. 4-11 from our data, fault-estimation RMSE per window, states against the
# baseline, ||z||/||d||, d_i(t), the design facts, the paper's claims against our numbers)
# into runs/seed004/case<k>/report.md.
#
# usage: scripts/reproduce_seed004.sh [--solve] [OUT_ROOT]
#   --solve    also run the solver on the printed LMIs (several minutes; without it the
#              report gives their structural proof of infeasibility)
#   OUT_ROOT   default runs/seed004
set -euo pipefail
REPO=$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=scripts/ros_env.sh
. "$REPO/scripts/ros_env.sh"
ft_setup
solve=()
out_root=$REPO/runs/seed004
while [ "$#" -gt 0 ]; do
    case "$1" in
        --solve) solve=(--search); shift ;;
        -h|--help) sed -n '2,14p' "${BASH_SOURCE[0]}"; exit 0 ;;
        -*) echo "reproduce_seed004.sh: unknown option $1" >&2; exit 2 ;;
        *) out_root=$1; shift ;;
    esac
done
mkdir -p "$out_root"
out_root=$(cd -P -- "$out_root" && pwd)
cd "$REPO"            # relative scenario paths in the reports' commands
for case in 1 2; do
    out="$out_root/case$case"
    bags=""
    for variant in printed verified; do
        scenario="params/seed004_case${case}_${variant}.yaml"
        echo "== seed 004 case $case, $variant gains, over ROS"
        bash "$REPO/scripts/run_formation.sh" --scenario "$scenario" --out "$out/ros_$variant"
        bags="${bags:+$bags,}$variant=$out/ros_$variant/bag"
    done
    echo "== seed 004 case $case: report"
    ( ft_exec ft-formation reproduce "params/seed004_case${case}_printed.yaml" \
        --bag "$bags" --out "$out" ${solve[@]+"${solve[@]}"} )
done
echo "reports: $out_root/case{1,2}/report.md"
