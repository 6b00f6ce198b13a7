#!/usr/bin/env bash
# One-time (idempotent) set-up: system packages for headless rendering, a virtual
# environment with the package (editable) and its dev tools. Safe to re-run.
#
#   bash scripts/setup.sh                      # .venv, python3, ".[dev]"
#
# Knobs (environment variables), for a second environment such as scripts/test.sh's
# numpy-2 one:
#   APF_VENV=.venv-np2     the environment's folder (relative to the repository)
#   PYTHON=python3.12      the interpreter it is made from
#   APF_EXTRAS=dev         the extras installed with the package
#   APF_PIP_EXTRA='numpy>=2'   more requirements resolved together with it
#
# Re-installs only when pyproject.toml or one of these knobs changed (a stamp file
# in the environment). System packages come from apt-get as root, or through
# `sudo -n`; without either, one line says which Debian package to install.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${APF_VENV:-.venv}
PY=${PYTHON:-python3}
EXTRAS=${APF_EXTRAS:-dev}
read -r -a PIP_EXTRA <<<"${APF_PIP_EXTRA:-}"

# apt_install PKG...: install Debian packages if we may, else say what is missing.
apt_install() {
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "setup: please install the system package(s) $* (Debian/Ubuntu names)" >&2
    return 0
  fi
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
      sudo=(sudo -n)
    else
      echo "setup: not root and no password-less sudo: please run 'sudo apt-get install $*'" >&2
      return 0
    fi
  fi
  echo "setup: installing system packages: $*"
  # ${a[@]+"${a[@]}"}: an empty array under `set -u` on bash < 4.4 (macOS)
  if ! { ${sudo[@]+"${sudo[@]}"} apt-get update -qq &&
    ${sudo[@]+"${sudo[@]}"} env DEBIAN_FRONTEND=noninteractive \
      apt-get install -y -qq "$@" >/dev/null; }; then
    echo "setup: apt-get could not install $*; please install it by hand" >&2
  fi
  return 0
}

# OSMesa (software OpenGL) for headless MuJoCo rendering on Linux. The ldconfig
# output is captured first: `ldconfig -p | grep -q` under pipefail fails when
# grep exits early and ldconfig dies of SIGPIPE.
have_osmesa() {
  local libs
  libs=$({ ldconfig -p || /sbin/ldconfig -p; } 2>/dev/null || true)
  case $libs in *libOSMesa.so*) return 0 ;; esac
  compgen -G '/usr/lib/libOSMesa.so*' >/dev/null || compgen -G '/usr/lib/*/libOSMesa.so*' >/dev/null
}
if [ "$(uname -s)" = Linux ] && ! have_osmesa; then
  apt_install libosmesa6
fi

pyver() { "$1" -c 'import sys; print(sys.version.split()[0])'; }
venv_ok() {
  [ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c 'import pip' >/dev/null 2>&1 || return 1
  # an interpreter asked for by name must be the one the environment was made from
  [ -z "${PYTHON:-}" ] || [ "$(pyver "$VENV/bin/python")" = "$(pyver "$PY")" ]
}
if ! venv_ok; then
  echo "setup: creating $VENV with $PY (Python $(pyver "$PY"))"
  rm -rf "$VENV"
  if ! "$PY" -m venv "$VENV" >/dev/null 2>&1; then
    # Debian/Ubuntu ship venv (ensurepip) separately, per Python version
    rm -rf "$VENV"
    apt_install "python$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')-venv"
    "$PY" -m venv "$VENV" || {
      echo "setup: cannot create a virtual environment with $PY" >&2
      exit 1
    }
  fi
fi

# the stamp: pyproject.toml, the knobs and the interpreter
key=$("$VENV/bin/python" - "$EXTRAS" ${PIP_EXTRA[@]+"${PIP_EXTRA[@]}"} <<'EOF'
import hashlib
import sys

h = hashlib.sha1(open("pyproject.toml", "rb").read())
h.update(repr((sys.argv[1:], sys.version)).encode())
print(h.hexdigest()[:12])
EOF
)
stamp=$VENV/.installed-$key
if [ ! -f "$stamp" ]; then
  echo "setup: installing apf-mujoco[$EXTRAS]${PIP_EXTRA[*]:+ ${PIP_EXTRA[*]}} into $VENV"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip >/dev/null
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -e ".[$EXTRAS]" \
    ${PIP_EXTRA[@]+"${PIP_EXTRA[@]}"}
  rm -f "$VENV"/.installed-*
  touch "$stamp"
fi
