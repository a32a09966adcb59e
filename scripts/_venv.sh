# Sourced by the scripts: create .venv with python3 and install the project
# with the extras in EXTRAS (scripts/check: the test tools; scripts/run:
# none, serving needs none of them), so that a fresh machine with only
# python3 works.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-python3}"
# tests/test_export.py builds the exported C library with the system
# compiler, also with the address and UB sanitizers (Debian's gcc brings them)
# tests/test_page.py drives a real headless browser: Debian's chromium
# through its chromedriver; tests/test_robot.py renders a video with EGL
EXTRAS="${EXTRAS-dev}"
need=()
if [ -n "$EXTRAS" ]; then  # the tests' system packages; serving needs none
command -v cc >/dev/null 2>&1 || need+=(gcc libc6-dev)
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v chromedriver >/dev/null 2>&1 || need+=(chromium-driver)
fi
# the robot's --video renders offscreen through EGL (Mesa)
if [[ ",$EXTRAS," == *",robot,"* ]] && ! ldconfig -p 2>/dev/null | grep -q libEGL_mesa; then
  need+=(libegl1 libegl-mesa0 libgl1-mesa-dri)
fi
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing ${need[*]} (apt-get) ..."
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  else
    echo "warning: missing ${need[*]}: the tests that need them will be skipped" \
         "(apt-get install ${need[*]})" >&2
  fi
fi
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
pyhash=$(sha256sum < pyproject.toml | cut -c1-16)
stamp=.venv/.installed-$pyhash-$(echo "$EXTRAS" | sha256sum | cut -c1-8)
# a venv installed with more extras (the tests') serves as well: run does not
# reinstall what check installed from the same pyproject.toml
if [ ! -f "$stamp" ] && { [ -n "$EXTRAS" ] || ! ls .venv/.installed-"$pyhash"-* >/dev/null 2>&1; }; then
  echo "installing the project into .venv (first run only) ..."
  # this machine's pip config lists local package folders that may not exist;
  # its warnings about them are noise
  .venv/bin/python -m pip install -q --upgrade pip 2> >(grep -v "^WARNING: Location" >&2)
  pre=()
  if [ -n "${PRECOMPILE:-}" ]; then
    # numpy, numba and lazy-loader first (as pyproject.toml asks), then
    # the kernels compile in the background while the rest installs: they
    # need nothing else, and their compile is most of a first build and
    # open. Each job PACKAGE:KIND:APPROACH (lutgen: the solvers;
    # lutserve: a policy's) is a process of its own.
    .venv/bin/python -m pip install -q --no-compile $(.venv/bin/python -c "import tomllib
deps = tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']
print(' '.join(d for d in deps if d.startswith(('numpy', 'numba', 'lazy-loader'))))") \
      2> >(grep -v "^WARNING: Location" >&2)
    for job in $PRECOMPILE; do
      IFS=: read -r pkg kind approach <<< "$job"
      PYTHONPATH="$ROOT" .venv/bin/python -c \
        "import $pkg; $pkg.precompile(['$kind'], ['$approach'])" >/dev/null 2>&1 &
      pre+=($!)
    done
  fi
  # --no-compile: byte-compiling every installed module was half of the
  # install (17 s of 34); Python compiles the ones it imports on first use
  .venv/bin/python -m pip install -q --no-compile -e ".${EXTRAS:+[$EXTRAS]}" 2> >(grep -v "^WARNING: Location" >&2)
  # a failed compile only means the first build or open compiles it
  for p in "${pre[@]}"; do wait "$p" || true; done
  rm -f .venv/.installed-*
  touch "$stamp"
fi
export PATH="$ROOT/.venv/bin:$PATH"
