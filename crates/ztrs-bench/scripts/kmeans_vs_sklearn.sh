#!/usr/bin/env bash
# Lloyd k-means, ztrs-vocab vs scikit-learn (same corpus, same k-means++ centres, same iterations).
# Usage: crates/ztrs-bench/scripts/kmeans_vs_sklearn.sh [dataset.ztrs] [k] [iterations]
# Defaults: out/all.ztrs (cargo xtask import --commonroad ../shared/data/commonroad --out out/all.ztrs),
# k = 8192, 20 iterations. Needs python3 with venv and network access to PyPI the first time.
set -euo pipefail
cd "$(dirname "$0")/../../.."
dataset=${1:-out/all.ztrs}
k=${2:-8192}
iters=${3:-20}
# KMEANS_BENCH_WORK: where the venv and the exported arrays live (default target/kmeans-bench).
work=${KMEANS_BENCH_WORK:-target/kmeans-bench}
venv=$work/venv
mkdir -p "$work"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet numpy scikit-learn threadpoolctl
fi
cargo xtask build-vocab --dataset "$dataset" --k "$k" --seed 0 --max-iter "$iters" --tol 0 \
  --out "$work/ours_k$k.npy" --corpus-out "$work/corpus.npy" --init-out "$work/init_k$k.npy"
"$venv/bin/python" crates/ztrs-bench/scripts/kmeans_vs_sklearn.py \
  "$work/corpus.npy" "$work/init_k$k.npy" "$work/ours_k$k.npy.json" "$iters"
