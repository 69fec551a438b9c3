# shellcheck shell=bash
#
# Library for the project's scripts: source it, then call
#
#   ft_setup                 set up and enter the environment (sources scripts/setup.sh:
#                            venv, requirements, colcon build, exports)
#   ft_resolve EXE           print <prefix>/lib/ft_formation/EXE, <prefix> being the first
#                            AMENT_PREFIX_PATH entry that registers ft_formation in its
#                            ament index: the file `ros2 run ft_formation EXE` starts
#   ft_exec EXE [ARGS...]    replace the shell with `ros2 run ft_formation EXE ARGS...`
#                            where `ros2` exists (system mode), else with the resolved
#                            executable; run it in a subshell, `( ft_exec agent ... ) &`,
#                            to keep the calling shell
#
# It sets no shell options of its own.

FT_ROS_ENV_REPO=$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")/.." && pwd)

ft_setup() {
    # shellcheck source=scripts/setup.sh
    . "$FT_ROS_ENV_REPO/scripts/setup.sh"
}

ft_resolve() {
    if [ "$#" -ne 1 ] || [ -z "$1" ]; then
        echo "usage: ft_resolve EXE" >&2
        return 2
    fi
    local exe=$1 prefix marker candidate
    local -a prefixes=()
    IFS=: read -r -a prefixes <<<"${AMENT_PREFIX_PATH:-}"
    for prefix in "${prefixes[@]}"; do
        [ -n "$prefix" ] || continue
        marker="$prefix/share/ament_index/resource_index/packages/ft_formation"
        if [ -f "$marker" ]; then
            candidate="$prefix/lib/ft_formation/$exe"
            if [ -f "$candidate" ] && [ -x "$candidate" ]; then
                printf '%s\n' "$candidate"
                return 0
            fi
            echo "ft_resolve: $candidate is missing or not executable" >&2
            return 1
        fi
    done
    echo "ft_resolve: package ft_formation not found in AMENT_PREFIX_PATH" \
        "(run ft_setup or source scripts/setup.sh)" >&2
    return 1
}

ft_exec() {
    if [ "$#" -lt 1 ]; then
        echo "usage: ft_exec EXE [ARGS...]" >&2
        return 2
    fi
    if command -v ros2 >/dev/null 2>&1; then
        exec ros2 run ft_formation "$@"
    fi
    local path
    path=$(ft_resolve "$1") || return 1
    shift
    exec "$path" "$@"
}
