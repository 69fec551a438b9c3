#!/usr/bin/env bash
# shellcheck shell=bash
#
# Idempotent set-up of ft_formation: run it (bash scripts/setup.sh) or source it
# (. scripts/setup.sh) from any directory.
#
# Mode (exported as FT_FORMATION_ROS):
#   system  /opt/ros/jazzy/setup.bash exists: that ROS is sourced, the venv is made with
#           --system-site-packages and only scripts/requirements.txt goes into it (numpy
#           held at the system's version), nodes are started with `ros2 run`.
#   wheels  otherwise, or when FT_FORMATION_FORCE_WHEELS=1: the ROS Python stack comes
#           from scripts/requirements-ros-wheels.txt (ros-jazzy-* wheels) into the venv.
#
# Steps, each done only when needed:
#   1. venv at $REPO/.venv (re-made if missing, broken, or made for the other mode);
#   2. pip install of the requirements when they (or the mode / python) changed: the
#      hash is kept in .venv/.ft_requirements.sha256;
#   3. colcon build of this repository into $REPO/.ws/{build,install,log} when any file
#      of the package changed (name, size and mtime of every file; stamp in .ws/);
#   4. the wrapper .venv/bin/ft-formation, which execs the installed console script;
#   5. exports: FT_FORMATION_ROS, FT_REPO, FT_VENV, FT_WS, VIRTUAL_ENV, PATH with
#      .venv/bin first, FASTRTPS_DEFAULT_PROFILES_FILE (params/fastdds_discovery.xml,
#      unless a profile is set), and the install's local_setup.bash sourced
#      (AMENT_PREFIX_PATH, PYTHONPATH). They last only when this file is sourced.
#
# One progress line per step goes to stderr; everything else to .ws/setup.log, whose
# tail is printed when a step fails. Environment knobs:
#   FT_FORMATION_FORCE_WHEELS=1   use the wheels even where /opt/ros/jazzy exists
#   FT_FORMATION_ROS_SETUP=FILE   ROS setup file for system mode (/opt/ros/jazzy/setup.bash)
#   FT_PYTHON=EXE                 interpreter for a wheels-mode venv (default python3)
#   FT_PIP_CONSTRAINT=FILE        extra pip constraints (e.g. numpy==1.26.4 to mimic
#                                 Ubuntu 24.04's Jazzy in wheels mode)
#   FT_SETUP_ALWAYS_BUILD=1       run colcon build even when nothing changed

_ft_setup_repo() {
    local here
    here=$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")" && pwd) || return 1
    (cd -P -- "$here/.." && pwd)
}

_ft_setup_mode() {
    local ros_setup="${FT_FORMATION_ROS_SETUP:-/opt/ros/jazzy/setup.bash}"
    if [ "${FT_FORMATION_FORCE_WHEELS:-0}" = "1" ]; then
        echo wheels
    elif [ -f "$ros_setup" ]; then
        echo system
    else
        echo wheels
    fi
}

# Source a setup file that is not written for `set -eu` without leaking options.
# ($- is read directly: `set +o` inside $(...) would report errexit as off.)
_ft_source_loose() {
    local _ft_flags=$- _ft_pipefail _ft_rc=0
    _ft_pipefail=$(shopt -po pipefail)
    set +eu
    # shellcheck disable=SC1090
    . "$1" || _ft_rc=$?
    case $_ft_flags in *e*) set -e ;; esac
    case $_ft_flags in *u*) set -u ;; esac
    eval "$_ft_pipefail"
    return "$_ft_rc"
}

# The work that may fail: run in a subshell with strict options.
_ft_setup_work() (
    set -euo pipefail
    repo=$1
    mode=$2
    venv="$repo/.venv"
    ws="$repo/.ws"
    log="$ws/setup.log"
    ros_setup="${FT_FORMATION_ROS_SETUP:-/opt/ros/jazzy/setup.bash}"
    mkdir -p "$ws"
    # Neither colcon nor the ament linters should look inside these folders.
    touch "$ws/COLCON_IGNORE" "$ws/AMENT_IGNORE"
    : >"$log"

    say() { printf '[ft setup] %s\n' "$*" >&2; }
    fail() {
        say "FAILED: $*  (log: $log)"
        tail -n 40 "$log" >&2 || true
        exit 1
    }
    now() { date +%s.%N; }
    since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f s", b - a }'; }
    hash_stdin() { sha256sum | cut -d' ' -f1; }

    # One set-up at a time per repository (tests and scripts may race).
    if command -v flock >/dev/null 2>&1; then
        exec 9>"$ws/setup.lock"
        flock 9
    fi

    if [ "$mode" = system ]; then
        _ft_source_loose "$ros_setup" >>"$log" 2>&1 || fail "sourcing $ros_setup"
        if [ -x /usr/bin/python3 ]; then base_python=/usr/bin/python3; else base_python=python3; fi
        venv_flags=(--system-site-packages)
    else
        base_python="${FT_PYTHON:-python3}"
        venv_flags=()
    fi
    command -v "$base_python" >/dev/null 2>&1 || fail "no $base_python on PATH"

    # 1. venv
    py="$venv/bin/python"
    want_system=false
    [ "$mode" = system ] && want_system=true
    venv_ok=false
    if [ -x "$py" ] && "$py" -c 'import sys' >/dev/null 2>&1 \
        && [ "$(cat "$venv/.ft_mode" 2>/dev/null || true)" = "$mode" ]; then
        venv_ok=true
    fi
    if ! "$venv_ok"; then
        t0=$(now)
        rm -rf "$venv"
        {
            echo "== python3 -m venv ${venv_flags[*]:-} $venv"
            "$base_python" -m venv "${venv_flags[@]}" "$venv"
        } >>"$log" 2>&1 || fail "python -m venv (on Debian/Ubuntu: apt-get install python3-venv)"
        echo "$mode" >"$venv/.ft_mode"
        touch "$venv/COLCON_IGNORE" "$venv/AMENT_IGNORE"
        say "venv: created $venv ($mode, system site packages: $want_system) in $(since "$t0")"
    else
        say "venv: ok ($mode)"
    fi

    # 2. requirements
    req_files=("$repo/scripts/requirements.txt")
    [ "$mode" = wheels ] && req_files+=("$repo/scripts/requirements-ros-wheels.txt")
    constraints="$venv/.ft_constraints.txt"
    : >"$constraints.new"
    if [ "$mode" = system ]; then
        # Keep the numpy that ROS's compiled message modules were built against.
        np_version=$("$py" -c 'import numpy; print(numpy.__version__)' 2>>"$log" || true)
        if [ -n "$np_version" ]; then
            echo "numpy==$np_version" >>"$constraints.new"
        fi
    fi
    if [ -n "${FT_PIP_CONSTRAINT:-}" ]; then
        cat "$FT_PIP_CONSTRAINT" >>"$constraints.new" || fail "reading FT_PIP_CONSTRAINT"
    fi
    mv "$constraints.new" "$constraints"
    req_hash=$({
        cat "${req_files[@]}" "$constraints"
        echo "$mode"
        "$py" -c 'import sys; print(sys.version)'
    } | hash_stdin)
    stamp="$venv/.ft_requirements.sha256"
    if [ "$(cat "$stamp" 2>/dev/null || true)" != "$req_hash" ]; then
        t0=$(now)
        pip_args=(-m pip install --disable-pip-version-check --no-input -c "$constraints")
        for f in "${req_files[@]}"; do pip_args+=(-r "$f"); done
        {
            echo "== $py ${pip_args[*]}"
            "$py" "${pip_args[@]}"
        } >>"$log" 2>&1 || fail "pip install of ${req_files[*]##*/}"
        echo "$req_hash" >"$stamp"
        rm -f "$ws/.ft_build.sha256"
        say "requirements: installed in $(since "$t0")"
    else
        say "requirements: up to date"
    fi

    # 3. colcon build
    src_hash=$({
        echo "$req_hash"
        find "$repo" \( -path "$repo/.git" -o -path "$repo/.venv" -o -path "$repo/.ws" \
            -o -path "$repo/runs" -o -path "$repo/build" -o -path "$repo/install" \
            -o -path "$repo/log" -o -name __pycache__ -o -name '*.egg-info' \
            -o -name .pytest_cache -o -name .hypothesis \) -prune \
            -o -type f -printf '%P %s %T@\n' | LC_ALL=C sort
    } | hash_stdin)
    build_stamp="$ws/.ft_build.sha256"
    if [ "${FT_SETUP_ALWAYS_BUILD:-0}" = "1" ] \
        || [ ! -f "$ws/install/ft_formation/share/ament_index/resource_index/packages/ft_formation" ] \
        || [ "$(cat "$build_stamp" 2>/dev/null || true)" != "$src_hash" ]; then
        t0=$(now)
        rm -f "$build_stamp"
        # A clean package build: files deleted from the sources must not linger.
        rm -rf "$ws/build/ft_formation" "$ws/install/ft_formation"
        {
            echo "== colcon build"
            # colcon is run by the venv's python so the executables' shebang is the
            # venv's interpreter (it sees the pip-only dependencies) in both modes.
            cd "$repo"
            COLCON_HOME="$ws/colcon_home" "$py" -c \
                'import sys; from colcon_core.command import main; sys.exit(main())' \
                --log-base "$ws/log" build \
                --base-paths "$repo" --build-base "$ws/build" --install-base "$ws/install"
        } >>"$log" 2>&1 || fail "colcon build"
        echo "$src_hash" >"$build_stamp"
        say "colcon build: done in $(since "$t0") -> $ws/install"
    else
        say "colcon build: up to date"
    fi

    # 4. the `ft-formation` command on PATH: a two-line wrapper in .venv/bin that execs
    # the console script colcon installed under lib/ft_formation (the file `ros2 run
    # ft_formation ft-formation` starts, so both ways run the same code). Chosen over
    # putting lib/ft_formation itself on PATH, which would also expose `agent`,
    # `recorder`, ... under generic names, and over a pip editable install, which would
    # install every console script into the venv and a second copy of the package
    # metadata beside colcon's. Like `ros2 run`, it needs the environment this file
    # exports (PYTHONPATH from the install's local_setup.bash).
    wrapper="$venv/bin/ft-formation"
    target="$ws/install/ft_formation/lib/ft_formation/ft-formation"
    wrapper_text=$(printf '#!/bin/sh\n# Made by scripts/setup.sh: the colcon-installed ft-formation.\nexec "%s" "$@"\n' "$target")
    if [ "$(cat "$wrapper" 2>/dev/null || true)" != "$wrapper_text" ] || [ ! -x "$wrapper" ]; then
        printf '%s\n' "$wrapper_text" >"$wrapper.new" && chmod 755 "$wrapper.new" \
            && mv "$wrapper.new" "$wrapper" || fail "writing $wrapper"
        say "ft-formation: $wrapper -> $target"
    fi
)

# Exports into the current shell (sourced) or for nothing (run): must not fail hard.
_ft_setup_exports() {
    local repo=$1 mode=$2
    local ros_setup="${FT_FORMATION_ROS_SETUP:-/opt/ros/jazzy/setup.bash}"
    export FT_FORMATION_ROS="$mode" FT_REPO="$repo" FT_VENV="$repo/.venv" FT_WS="$repo/.ws"
    if [ "$mode" = system ]; then
        _ft_source_loose "$ros_setup" || return 1
    fi
    export VIRTUAL_ENV="$FT_VENV"
    case ":$PATH:" in
        *":$FT_VENV/bin:"*) ;;
        *) export PATH="$FT_VENV/bin:$PATH" ;;
    esac
    if [ "$mode" = wheels ]; then
        # The ros-jazzy-* wheels register their packages in the venv's ament index.
        case ":${AMENT_PREFIX_PATH:-}:" in
            *":$FT_VENV:"*) ;;
            *) export AMENT_PREFIX_PATH="$FT_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
        esac
    fi
    # Fast DDS discovery timing of every node (params/fastdds_discovery.xml says why),
    # unless the user gave a profile of their own.
    if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}${FASTDDS_DEFAULT_PROFILES_FILE:-}" ]; then
        export FASTRTPS_DEFAULT_PROFILES_FILE="$repo/params/fastdds_discovery.xml"
    fi
    _ft_source_loose "$FT_WS/install/local_setup.bash" || return 1
}

ft_setup_main() {
    local repo mode
    repo=$(_ft_setup_repo) || return 1
    mode=$(_ft_setup_mode)
    printf '[ft setup] mode: %s (repo %s)\n' "$mode" "$repo" >&2
    _ft_setup_work "$repo" "$mode" || return 1
    _ft_setup_exports "$repo" "$mode" || {
        printf '[ft setup] FAILED: sourcing the environment\n' >&2
        return 1
    }
}

if [ "${BASH_SOURCE[0]}" != "$0" ]; then
    ft_setup_main
else
    set -euo pipefail
    ft_setup_main
fi
