#!/usr/bin/env bash
# Reproduce seed 000's three examples: each runs offline and over ROS (one process per
# agent, scripts/run_formation.sh), then `ft-formation reproduce` writes its report
# (Markdown + PNG: the paper's figures from our data, its claims against our numbers, the
# gain verification) into runs/seed000/<example>/.
set -euo pipefail
REPO=$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=scripts/ros_env.sh
. "$REPO/scripts/ros_env.sh"
ft_setup
out_root=${1:-$REPO/runs/seed000}
for ex in 1 2 3; do
    scenario="$REPO/params/seed000_example$ex.yaml"
    out="$out_root/example$ex"
    echo "== seed 000 example $ex"
    bash "$REPO/scripts/run_formation.sh" --scenario "$scenario" --out "$out/ros"
    ( ft_exec ft-formation reproduce "$scenario" --bag "$out/ros/bag" --out "$out" --search )
done
echo "reports: $out_root/example{1,2,3}/report.md"
