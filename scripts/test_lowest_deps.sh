#!/usr/bin/env bash
# Test the project at its declared dependency floors (issue 17, item 7).
#
# Creates a fresh virtual environment outside the repo, installs every direct dependency
# of `seededgrasp[test,serve]` at the lowest version pyproject.toml allows
# (`uv pip install --resolution lowest-direct`), records what got installed, and runs a
# representative subset of the test suite with it. When an install, an import or a test
# fails here, a floor in pyproject.toml is too low: raise it (with a comment saying why).
#
# Usage: bash scripts/test_lowest_deps.sh [VENV_DIR]     (default /tmp/sg-lowest)
#   TORCH=torch==2.13.0   the torch pin (installed first, with plain pip)
#   PYTEST_ARGS="..."     replace the default list of test paths
set -euo pipefail

# The project is this script's folder's parent, so it works on any clone.
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${1:-/tmp/sg-lowest}"
TORCH="${TORCH:-torch==2.13.0}"
PYTHON="${PYTHON:-python3}"

# The venv must live outside the repo (it is thrown away and rebuilt every run).
case "$(realpath -m "$VENV")/" in
    "$REPO"/*) echo "VENV_DIR must be outside the repo: $VENV" >&2; exit 2 ;;
esac

# 1. A fresh virtual environment.
rm -rf "$VENV"
"$PYTHON" -m venv "$VENV"
PY="$VENV/bin/python"

# 2. torch first, pinned, with plain pip (which reads this machine's pip config: a CPU
#    build from local disk here). A plain `torch` would pull a multi-GB CUDA build.
"$PY" -m pip install --quiet --disable-pip-version-check "$TORCH"
# Pin the exact build pip just installed (e.g. 2.13.0+cpu) for the resolver below, so it
# keeps that one and never picks another torch.
TORCH_VERSION="$("$PY" -c 'import importlib.metadata as m; print(m.version("torch"))')"
OVERRIDES="$VENV/torch-override.txt"
echo "torch==$TORCH_VERSION" > "$OVERRIDES"

# 3. uv, into the same venv.
"$PY" -m pip install --quiet --disable-pip-version-check uv
UV="$VENV/bin/uv"

# 4. The project with every direct dependency at its floor. uv does not read pip's config:
#    hand it the local wheel folder (where the CPU torch lies) when there is one.
UV_EXTRA=()
[ -d /opt/wheels ] && UV_EXTRA+=(--find-links /opt/wheels)
"$UV" pip install --python "$PY" "${UV_EXTRA[@]}" \
    --resolution lowest-direct \
    --override "$OVERRIDES" --constraint "$OVERRIDES" \
    -e "$REPO[test,serve]"

# The torch build must still be the one pinned above.
GOT_TORCH="$("$PY" -c 'import importlib.metadata as m; print(m.version("torch"))')"
if [ "$GOT_TORCH" != "$TORCH_VERSION" ]; then
    echo "torch changed from $TORCH_VERSION to $GOT_TORCH" >&2
    exit 1
fi

# 5. Record what was installed (outside the repo, next to the venv).
FREEZE="$VENV/lowest-freeze.txt"
"$UV" pip freeze --python "$PY" > "$FREEZE"
echo "installed versions: $FREEZE"

# 6. A representative subset of the tests (not the whole suite: a few minutes on 2 cores).
#    Paths that do not exist in this checkout are skipped.
DEFAULT_TESTS=(tests/representation tests/model tests/flow tests/predict/test_refine.py
    tests/dataset/test_split_recipes.py tests/test_geometry.py tests/test_io.py
    tests/grippers tests/scenes
    tests/test_cli.py tests/dataset/test_store.py tests/serve)  # tyro, zarr, fastapi/uvicorn
# Needs google-genai (the `vlm` extra), which this run does not install.
DESELECT=(--deselect
    tests/serve/test_serve.py::test_a_depth_request_with_an_instruction_seeds_through_the_vlm)
if [ -n "${PYTEST_ARGS:-}" ]; then
    read -r -a TESTS <<< "$PYTEST_ARGS"
    DESELECT=()
else
    TESTS=()
    for t in "${DEFAULT_TESTS[@]}"; do
        if [ -e "$REPO/$t" ]; then TESTS+=("$t"); else echo "skipping missing $t" >&2; fi
    done
fi
cd "$REPO"
MUJOCO_GL="${MUJOCO_GL:-egl}" "$PY" -m pytest -q -x -p no:cacheprovider "${DESELECT[@]}" "${TESTS[@]}"
