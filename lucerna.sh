#!/usr/bin/env bash
# Lucerna's one entry point for developers and CI. Every verb first makes sure .venv
# (inside the checkout, git-ignored) exists and matches requirements.lock:
#   - created on first use with python3.11 (or python3 if that is 3.11, or $LUCERNA_PYTHON);
#   - reused afterwards: nothing is installed unless requirements.lock (or the pinned pip,
#     or the interpreter) changed since the last install, which is recorded in .venv.
#
# Verbs:
#   setup            create / update .venv only
#   demo [ARGS]      compute the bundled demo scene headless: batch.py --json out/summary.json --report out/ ARGS
#   test [ARGS]      run the whole test suite (pytest ARGS); under CI (CI set) first cluster-setup
#   lint [ARGS]      ruff check . (or ruff check ARGS)
#   build [ARGS]     build the Blender extension, one zip per platform: dist/lucerna-<version>-<platform>.zip
#                    (scripts/build_extension.py ARGS; prints a table of the zips and their wheels)
#   matrix [ARGS]    compatibility run: bpy 4.2 LTS / 4.5 LTS / 5.0 (own venvs in .cache/matrix/) x add-on
#                    tests, demo; the solver and report tests on numpy 2 (scripts/matrix.py ARGS); slow
#   bench [ARGS]     also install requirements-bench.txt (pyradiance); with ARGS, run `python ARGS`
#   python [ARGS]    run the venv's python (e.g. ./lucerna.sh python batch.py scene.blend)
#   cluster-setup    create / update .cache/cluster-venv from requirements-cluster.txt (Ray, for
#                    python -m solver --backend ray and its test; never in .venv nor the extension)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="$ROOT/.venv"
PY="$VENV/bin/python"
LOCK="$ROOT/requirements.lock"
BENCH_REQS="$ROOT/requirements-bench.txt"
STAMP="$VENV/.lucerna-lock"
BENCH_STAMP="$VENV/.lucerna-bench"
PIP_VERSION="26.3"

say() { printf 'lucerna: %s\n' "$*" >&2; }
die() { say "error: $*"; exit 1; }

usage() {
    sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'
}

pip_flags=(--disable-pip-version-check --no-input --require-virtualenv)
if [[ -n "${CI:-}" || ! -t 1 ]]; then
    pip_flags+=(--progress-bar off)
fi

is_py311() { "$1" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' >/dev/null 2>&1; }

find_python() {
    local candidates=(python3.11 python3)
    [[ -n "${LUCERNA_PYTHON:-}" ]] && candidates=("$LUCERNA_PYTHON")
    local c
    for c in "${candidates[@]}"; do
        if command -v "$c" >/dev/null 2>&1 && is_py311 "$c"; then
            command -v "$c"
            return 0
        fi
    done
    die "Python 3.11 is required (bpy 5.0.1 is built for CPython 3.11 only) and was not found as" \
        "${candidates[*]}; install it or set LUCERNA_PYTHON=/path/to/python3.11"
}

# What an installed .venv must have been made from; changes when the lock, pip or the interpreter change.
wanted_stamp() {
    printf 'lock %s\npip %s\npython %s\n' \
        "$(sha256sum "$LOCK" | cut -d' ' -f1)" "$PIP_VERSION" \
        "$("$PY" -c 'import sys; print(sys.version.split()[0])')"
}

# provision_venv DIR LABEL LOCKFILE REQS STAMP WANT CHECK RECREATE_MSG CREATE_HINT SHOW_VERSION
# The steps both venvs share: a Python 3.11 venv at DIR (LABEL in the messages) with REQS
# installed under the pinned pip; an flock on LOCKFILE keeps two commands from installing into it
# at once; nothing is installed while the file STAMP holds what the function WANT prints. After an
# install the function CHECK verifies the venv (it dies if not; it may also drop what the install
# made stale) and WANT's output is written to STAMP. RECREATE_MSG is said when DIR has no working
# Python 3.11 (empty: nothing said); CREATE_HINT follows "could not create LABEL"; SHOW_VERSION
# (1 or 0): the creation message names the base interpreter's version.
provision_venv() {
    local dir="$1" label="$2" lockfile="$3" reqs="$4" stamp="$5" want="$6" check="$7"
    local recreate_msg="$8" create_hint="$9" show_version="${10}"
    local vpy="$dir/bin/python"
    mkdir -p "$ROOT/.cache"
    # fd 9 (bash 3.2 has no {var} redirections): the two venvs are never provisioned at once
    exec 9>"$lockfile"
    if command -v flock >/dev/null 2>&1; then
        flock 9
    fi

    if [[ -e "$dir" ]] && ! is_py311 "$vpy"; then
        [[ -n "$recreate_msg" ]] && say "$recreate_msg"
        rm -rf "$dir"
    fi
    if [[ ! -e "$dir" ]]; then
        local base
        base="$(find_python)"
        if [[ "$show_version" == 1 ]]; then
            say "creating $label with $base ($("$base" --version 2>&1))"
        else
            say "creating $label with $base"
        fi
        "$base" -m venv "$dir" || die "could not create $label$create_hint"
    fi

    if [[ -f "$stamp" && "$(cat "$stamp")" == "$("$want")" ]]; then
        exec 9>&-
        return 0
    fi

    local t0=$SECONDS
    say "installing $(basename "$reqs") into $label"
    if [[ "$("$vpy" -m pip --version 2>/dev/null | cut -d' ' -f2)" != "$PIP_VERSION" ]]; then
        "$vpy" -m pip install "${pip_flags[@]}" --quiet "pip==$PIP_VERSION"
    fi
    "$vpy" -m pip install "${pip_flags[@]}" -r "$reqs"
    "$check"
    "$want" >"$stamp"
    say "$label ready ($((SECONDS - t0)) s)"
    exec 9>&-
}

check_venv() {
    # Exactly the locked versions (pip check cannot be used: it rejects the bpy wheel's cp39 tag).
    "$PY" "$ROOT/scripts/check_env.py" || die ".venv does not match requirements.lock"
    rm -f "$BENCH_STAMP"  # the bench packages are installed on top of the lock: again after it changed
}

ensure_venv() {
    [[ -f "$LOCK" ]] || die "$LOCK is missing"
    provision_venv "$VENV" ".venv" "$ROOT/.cache/venv.lock" "$LOCK" "$STAMP" wanted_stamp check_venv \
        ".venv exists but has no working Python 3.11: recreating it" \
        " (on Debian/Ubuntu: apt-get install python3.11-venv)" 1
}

ensure_bench() {
    local want
    want="$(sha256sum "$BENCH_REQS" | cut -d' ' -f1) $(cat "$STAMP")"
    if [[ -f "$BENCH_STAMP" && "$(cat "$BENCH_STAMP")" == "$want" ]]; then
        return 0
    fi
    say "installing requirements-bench.txt into .venv"
    # The lock as constraints: a benchmark dependency can never move a locked version.
    "$PY" -m pip install "${pip_flags[@]}" -r "$BENCH_REQS" -c "$LOCK"
    printf '%s' "$want" >"$BENCH_STAMP"
}

# Ray (requirements-cluster.txt) in a venv of its own: it must never reach .venv (whose
# wheels the Blender extension bundles) nor move a locked version there.
CLUSTER_VENV="$ROOT/.cache/cluster-venv"
CLUSTER_REQS="$ROOT/requirements-cluster.txt"
CLUSTER_STAMP="$CLUSTER_VENV/.lucerna-cluster"

# What an installed cluster venv must have been made from (no newline: the stamp as written before).
cluster_stamp() {
    printf '%s' "$(sha256sum "$CLUSTER_REQS" | cut -d' ' -f1) pip $PIP_VERSION"
}

check_cluster() {
    "$CLUSTER_VENV/bin/python" -c 'import ray, numpy, scipy, embreex' || die ".cache/cluster-venv cannot import ray"
}

ensure_cluster() {
    [[ -f "$CLUSTER_REQS" ]] || die "$CLUSTER_REQS is missing"
    provision_venv "$CLUSTER_VENV" ".cache/cluster-venv" "$ROOT/.cache/cluster-venv.lock" "$CLUSTER_REQS" \
        "$CLUSTER_STAMP" cluster_stamp check_cluster "" "" 0
}

verb="${1:-help}"
[[ $# -gt 0 ]] && shift
cd "$ROOT"

case "$verb" in
    setup)
        ensure_venv
        ;;
    demo)
        ensure_venv
        [[ -f "$ROOT/batch.py" ]] || die "batch.py (the headless entry point) is not in this checkout yet"
        mkdir -p "$ROOT/out"
        exec "$PY" "$ROOT/batch.py" --json out/summary.json --report out/ "$@"
        ;;
    test)
        ensure_venv
        if [[ -n "${CI:-}" ]]; then
            ensure_cluster  # the Ray backend's test must run in CI (tests/solver/test_ray_backend.py)
        fi
        exec "$PY" -m pytest "$@"
        ;;
    lint)
        ensure_venv
        if [[ $# -eq 0 ]]; then set -- .; fi
        exec "$PY" -m ruff check "$@"
        ;;
    build)
        ensure_venv
        exec "$PY" "$ROOT/scripts/build_extension.py" "$@"
        ;;
    matrix)
        ensure_venv
        exec "$PY" "$ROOT/scripts/matrix.py" "$@"
        ;;
    bench)
        ensure_venv
        ensure_bench
        if [[ $# -gt 0 ]]; then
            exec "$PY" "$@"
        fi
        say "benchmark dependencies installed; run one with ./lucerna.sh bench benchmarks/<script>.py"
        ;;
    python)
        ensure_venv
        exec "$PY" "$@"
        ;;
    cluster-setup)
        ensure_cluster
        ;;
    help | -h | --help)
        usage
        ;;
    *)
        usage >&2
        die "unknown verb: $verb"
        ;;
esac
