#!/usr/bin/env bash
# Makes sure libtorch 2.13.0 (for tch 0.26) is present and prints the LIBTORCH directory.
# It installs the CPU libraries of the PyPI torch wheel into a project venv (.venv/) without
# its Python dependencies; the build links libtorch_cpu and libc10 from there. Run again: a no-op.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv=${BBSEA_VENV:-$root/.venv}
py=$venv/bin/python
if [ ! -x "$py" ]; then
  python3 -m venv "$venv" >&2
fi
site=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
if [ ! -f "$site/torch/lib/libtorch_cpu.so" ]; then
  echo "bbsea: installing libtorch 2.13.0 into $venv (about 1.2 GB, once)" >&2
  "$py" -m pip install -q --disable-pip-version-check --no-deps \
    torch==2.13.0 nvidia-cuda-runtime==13.0.96 nvidia-cuda-cupti==13.0.85 >&2
fi
ln -sfn "$site/torch" "$venv/libtorch"
echo "$site/torch"
