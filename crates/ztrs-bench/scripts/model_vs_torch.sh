#!/usr/bin/env bash
# The ZTRS network and loss in PyTorch (model_vs_torch.py) beside ztrs-model's candle ones: a check that
# both compute the same thing on our checkpoint, and the batch-16 training-step time.
# Usage: crates/ztrs-bench/scripts/model_vs_torch.sh --config xtask/configs/model/cpu.toml
#          [--check DIR] [--vocab data-fixtures/vocab/navsim_8192.npy] [--threads 2] [--repeats 3]
# Normally run by `cargo xtask bench model --torch`, which writes the check DIR. The first run makes a
# venv with torch (CPU use; PyPI's wheel pulls its CUDA libraries, several GB), numpy and safetensors.
# TORCH_BENCH_WORK: where the venv lives (default target/torch-bench).
set -euo pipefail
cd "$(dirname "$0")/../../.."
work=${TORCH_BENCH_WORK:-target/torch-bench}
venv=$work/venv
mkdir -p "$work"
if ! "$venv/bin/python" -c "import torch, numpy, safetensors" 2>/dev/null; then
  echo "model_vs_torch.sh: making $venv (torch, numpy, safetensors from PyPI)" >&2
  python3 -m venv "$venv"
  # pip's output goes to stderr: stdout carries only the figures.
  "$venv/bin/pip" install --quiet torch numpy safetensors 1>&2
fi
exec "$venv/bin/python" crates/ztrs-bench/scripts/model_vs_torch.py "$@"
