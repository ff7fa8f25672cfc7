#!/usr/bin/env bash
# Copy what the study's tables and figures are made from (config.yaml, eval.csv, train.csv, meta.json, the toy
# trajectories) out of a stage's output folder into this repository, for the runs that finished (meta.json's
# status; a run still training or stopped is left out until it finishes). Usage: bash collect.sh OUT_DIR STAGE
set -euo pipefail
src=${1:?usage: collect.sh OUT_DIR STAGE}
dst="$(cd "$(dirname "$0")" && pwd)/${2:?usage: collect.sh OUT_DIR STAGE}"
cd "$src"
find . -name config.yaml -not -path '*/.hydra/*' | while read -r config; do
  run=$(dirname "$config")
  python3 -c 'import json, sys; sys.exit(json.load(open(sys.argv[1]))["status"] != "finished")' "$run/meta.json" \
    || continue
  mkdir -p "$dst/$run"
  cp "$run"/{config.yaml,eval.csv,train.csv,meta.json} "$dst/$run/"
  if [ -d "$run/trajectories" ]; then cp -r "$run/trajectories" "$dst/$run/"; fi
done
