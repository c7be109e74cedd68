#!/usr/bin/env bash
# Time homotopy_core.warm_up() when numba has nothing cached: the first start on a new machine.
# Run in the activated workspace (source ros2_ws/activate). Works on a copy; the tree is untouched.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
copy=$(mktemp -d)
trap 'rm -rf "$copy"' EXIT
cp -r "$here/homotopy_core/homotopy_core" "$copy/"
find "$copy" \( -name '*.nbi' -o -name '*.nbc' \) -delete
cd "$copy"
python -c 'import time, homotopy_core as h; t = time.perf_counter(); h.warm_up(); print(f"compile + warm_up: {time.perf_counter() - t:.1f} s")'
python -c 'import time, homotopy_core as h; t = time.perf_counter(); h.warm_up(); print(f"again, from the cache: {time.perf_counter() - t:.2f} s")'
