#!/usr/bin/env bash
# The fit benchmark of issue 3, side by side: the Python reference (../shared/tools/ref_fit.py,
# sine-varpro and bezier-varpro) and `motionenc fit`, on the same trajectory, one core each.
# The trajectory is the reference's PCA-32 of the 70 Bandai clips `*_001.bvh`, cut to 376
# windows of 30 frames that share their boundary frame (10,905 frames).
#   tools/fit_benchmark.sh [rounds]        (the Bandai set must be unpacked in data/: run
#                                           `cargo test` once, or see the README)
# Ours reports the fastest and the median of 10 runs (`fit --repeat 10`); the reference
# times one run.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
shared="${MOTIONENC_SHARED:-$root/../shared}"
data="$root/data/Bandai-Namco-Research-Motiondataset-2/data"
rounds="${1:-3}"
[ -d "$data" ] || { echo "error: $data not found (run cargo test once to unpack it)" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

python3 "$shared/tools/ref_fit.py" --dump "$work/all.npy" "$data"/*_001.bvh
python3 -c "import numpy as np; np.save('$work/z.npy', np.load('$work/all.npy')[:29 * 376 + 1])"
cargo build --release -q -p motionenc-cli
bin="$root/target/release/motionenc"

for round in $(seq "$rounds"); do
  echo "round $round"
  OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
    python3 "$shared/tools/ref_fit.py" --npy "$work/z.npy" --only sine-varpro,bezier-varpro \
    --windows 376 | sed 's/^/  python /'
  for encoding in sine bezier; do
    "$bin" fit "$work/z.npy" --encoding "$encoding" --threads 1 --repeat 10 --json | python3 -c "
import json, sys
d = json.load(sys.stdin)
free = d['windows_per_s_free_ends']
extra = '' if free is None else ', free ends %.0f (median %.0f) windows/s mse %.7f' % (
    free, d['windows_per_s_free_ends_median'], d['mse_free_ends'])
print('  motionenc %s: windows=%d windows_per_s=%.0f (median %.0f) mse=%.7f%s'
      % (d['encoding'], d['windows'], d['windows_per_s'], d['windows_per_s_median'], d['mse'],
         extra))"
  done
done
