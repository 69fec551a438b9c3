#!/usr/bin/env bash
# Run the whole test suite: set up (scripts/setup.sh), then `python -m pytest -q test/`
# from the repository root with the colcon install sourced. Extra arguments go to pytest.
# Tests import ft_formation from the source tree (repository root first on PYTHONPATH);
# the installed executables are found through the ament index (AMENT_PREFIX_PATH).
# Exit code: pytest's, except that "no tests collected" (5) is a failure (1).
set -euo pipefail

repo=$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)

# shellcheck source=scripts/setup.sh
. "$repo/scripts/setup.sh"

cd "$repo"
export PYTHONPATH="$repo${PYTHONPATH:+:$PYTHONPATH}"

rc=0
"$FT_VENV/bin/python" -m pytest -q test/ "$@" || rc=$?
if [ "$rc" -eq 5 ]; then
    echo "test.sh: pytest collected no tests; counting that as a failure" >&2
    rc=1
fi
exit "$rc"
