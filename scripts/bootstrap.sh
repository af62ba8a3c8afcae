#!/usr/bin/env bash
# Create (or refresh) the project venv in .venv with everything dmp-teach needs.
# Sourced by scripts/run and scripts/test; safe to run repeatedly (it reinstalls only when
# pyproject.toml or requirements.lock changed since the last install).
#
# The versions are locked: requirements.lock holds the exact versions the suite was last green
# with, and is applied as pip constraints. DMP_TEACH_LATEST=1 (`./scripts/test --latest`) uses
# a second venv, .venv-latest, with the newest versions pyproject.toml allows instead.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${PYTHON:-python3}"
lock="$root/requirements.lock"
if [ "${DMP_TEACH_LATEST:-0}" = 1 ]; then
    venv="$root/.venv-latest"
    constraints=()
else
    venv="$root/.venv"
    constraints=(-c "$lock")
fi

# Debian packages: MuJoCo's headless rendering needs an OpenGL backend (EGL via libegl1 + Mesa
# is preferred; otherwise OSMesa, Debian's libosmesa6), and scripts/test names the command-line
# tools its tests drive in DMP_TEACH_TOOLS (tmux, zsh). What is missing is installed, when we are
# allowed to, by one apt-get in the background while pip installs the Python packages below: on a
# fresh machine the two downloads overlap instead of adding up.
debian=()
for tool in ${DMP_TEACH_TOOLS:-}; do
    command -v "$tool" >/dev/null || debian+=("$tool")
done
if [ -z "${MUJOCO_GL:-}" ]; then
    if ldconfig -p 2>/dev/null | grep -q "libEGL.so.1" && ldconfig -p 2>/dev/null | grep -q "libEGL_mesa"; then
        export MUJOCO_GL=egl
    else
        ldconfig -p 2>/dev/null | grep -q "libOSMesa" || debian+=(libosmesa6)
        export MUJOCO_GL=osmesa
    fi
fi
apt_pid=""
if [ "${#debian[@]}" -gt 0 ]; then
    if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
        echo "dmp-teach: installing ${debian[*]} (Debian packages) in the background" >&2
        (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${debian[@]}") \
            >/dev/null 2>&1 &
        apt_pid=$!
    else
        echo "dmp-teach: ${debian[*]} missing and not installable here (needs root and apt-get)" >&2
    fi
fi

if [ ! -x "$venv/bin/python" ]; then
    echo "dmp-teach: creating virtual environment in $venv" >&2
    "$python" -m venv "$venv"
    "$venv/bin/python" -m pip install -q --upgrade pip >/dev/null
fi

stamp="$venv/.dmp-teach-installed"
if [ "${DMP_TEACH_LATEST:-0}" = 1 ]; then
    want="latest $(date +%F) $(sha256sum "$root/pyproject.toml" | cut -d' ' -f1)"
else
    want="$(cat "$root/pyproject.toml" "$lock" | sha256sum | cut -d' ' -f1)"
fi
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "dmp-teach: installing dmp-teach and its dependencies into $venv" >&2
    log="$venv/pip-install.log"
    # --no-compile: pip would byte-compile all ~10,000 modules of the venv (36 CPU-s of its
    # ~74 s on the 2-core test machine, 2026-12-24); Python compiles the few it imports on
    # first use instead (PYTHONDONTWRITEBYTECODE is unset below, so that is once)
    if ! "$venv/bin/python" -m pip install -q --no-compile --upgrade --upgrade-strategy eager \
        "${constraints[@]}" -e "$root[dev]" >"$log" 2>&1; then
        grep -v "^WARNING: Location" "$log" >&2 || true
        echo "dmp-teach: pip install failed (full log: $log)" >&2
        exit 1
    fi
    "$venv/bin/python" -c "import dmp_teach, mujoco, osqp, textual" \
        || { echo "dmp-teach: installation failed (see pip output above)" >&2; exit 1; }
    echo "$want" > "$stamp"
fi

if [ -n "$apt_pid" ] && ! wait "$apt_pid"; then
    echo "dmp-teach: could not install ${debian[*]}; rendering or the tests that drive them will fail" >&2
fi
export PYOPENGL_PLATFORM="${PYOPENGL_PLATFORM:-$MUJOCO_GL}"
# Python may write its bytecode caches (__pycache__ in the venv and in the tree, ignored by git):
# with PYTHONDONTWRITEBYTECODE set (as on some CI images), every Python process compiled what it
# imports again (the venv is installed without byte-compiling, above), and pytest re-rewrote
# every test module's asserts on each start.
unset PYTHONDONTWRITEBYTECODE
export PATH="$venv/bin:$PATH"
