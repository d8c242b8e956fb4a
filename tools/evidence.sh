#!/usr/bin/env bash
# Runs or resumes the evidence runs of a run list, one after another.
#
#   tools/evidence.sh docs/evidence/state_sac.runs [NAME ...]
#
# Each line of a run list is "NAME key=value ..." (rltsc_train settings;
# '#' starts a comment). A run trains into runs/NAME and logs to
# runs/NAME.log; one with a checkpoint resumes from it, a finished one
# (runs/NAME/learner.pt) is skipped. When a run ends (finished or stopped),
# its config.yaml, eval.csv and train.csv are copied to docs/evidence/NAME_*.
# Given NAMEs, only those lines run. Ctrl-C stops the current run with a
# checkpoint and ends the list.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TRAIN="$ROOT/build/devel/lib/rltsc_agent/rltsc_train"
list="${1:?usage: tools/evidence.sh RUNLIST [NAME ...]}"
shift
[ -x "$TRAIN" ] || { echo "evidence: $TRAIN is not built (./rltsc.sh build)" >&2; exit 1; }
[ -f "$list" ] || { echo "evidence: run list '$list' does not exist" >&2; exit 1; }

publish() {  # copies a run's logs beside the evidence, under its name
  local name="$1" dir="$ROOT/runs/$1"
  for file in config.yaml eval.csv train.csv; do
    [ -f "$dir/$file" ] && cp "$dir/$file" "$ROOT/docs/evidence/${name}_${file}"
  done
  return 0
}

stopped=0
trap 'stopped=1' INT TERM
while read -r name settings; do
  [[ -z "$name" || "$name" == \#* ]] && continue
  if [ $# -gt 0 ] && [[ " $* " != *" $name "* ]]; then continue; fi
  dir="$ROOT/runs/$name"
  if [ -f "$dir/learner.pt" ]; then
    echo "evidence: $name finished, skipped"
    publish "$name"
    continue
  fi
  resume=()
  [ -f "$dir/checkpoint/trainer.state" ] && resume=(resume="$dir/checkpoint")
  echo "evidence: $name ${resume[*]:-(fresh)} $(date -Is)" | tee -a "$dir.log"
  mkdir -p "$dir"
  # shellcheck disable=SC2086  # settings are words by design
  "$TRAIN" $settings output_dir="$dir" "${resume[@]}" >>"$dir.log" 2>&1 &
  child=$!
  while ! wait "$child"; do
    if [ "$stopped" -eq 1 ]; then kill -INT "$child" 2>/dev/null || true; else break; fi
  done
  publish "$name"
  [ "$stopped" -eq 1 ] && { echo "evidence: stopped during $name"; exit 130; }
done <"$list"
