#!/usr/bin/env bash
# Runs or resumes the evidence runs of a run list, one after another.
#
#   tools/evidence.sh docs/evidence/state_sac.runs [NAME ...] [key=value ...]
#   tools/evidence.sh status docs/evidence/state_sac.runs [NAME ...]
#   tools/evidence.sh publish docs/evidence/state_sac.runs [NAME ...]
#
# Each line of a run list is "NAME key=value ..." (rltsc_train settings;
# '#' starts a comment). A run trains into runs/NAME and logs to
# runs/NAME.log; one with a checkpoint resumes from it, a finished one
# (runs/NAME/learner.pt) is skipped, and so is one without a checkpoint here
# whose published eval.csv reaches its env_steps (it finished on another
# machine: runs/ is not in git); so is one that a trainer is writing into
# already (another list's, or one started by hand). When a run ends
# (finished or stopped), its config.yaml, eval.csv and train.csv (and eval_levels.csv) are copied
# to docs/evidence/NAME_*. A fresh start over published logs of an earlier
# attempt (its checkpoint gone with another machine) first moves those aside
# as docs/evidence/NAME_attemptN_*, so that no curve is lost.
# Given NAMEs, only those lines run (a NAME the list lacks is an error).
# key=value words on the command line
# go after each run's own settings and win over them: for what belongs to
# the machine, not the run (threads=2 where nothing else runs beside it);
# the run's config.yaml records them. Ctrl-C stops the current run with a
# checkpoint and ends the list.
#
# status: one line per run, without touching it: finished (its last
# evaluation), running (its process, progress and last evaluation),
# stopped with a checkpoint (where it would resume), or not started; then
# the last evaluation of each earlier attempt published as NAME_attemptN_*.
#
# publish: copies the logs of each run that has any here to docs/evidence/
# now, running or not (whole rows only), so that a long run's curve so far
# can be committed without stopping it; never over published logs that
# reach further (another machine's attempt).
#
# The trainer: $RLTSC_TRAIN, else rltsc_train of the sourced workspaces,
# else this tree's build/. A copy of rltsc_train kept outside a workspace
# (to pin a long run's binary while the tree is rebuilt) finds the configs
# and models through RLTSC_CONFIG_DIR and RLTSC_MJCF_DIR.
# RLTSC_EVIDENCE_RUNS and RLTSC_EVIDENCE_PUBLISH move runs/ and
# docs/evidence/ elsewhere (the tests use them).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
find_trainer() {  # $RLTSC_TRAIN, then the sourced workspaces, then this tree's build
  [ -n "${RLTSC_TRAIN:-}" ] && { echo "$RLTSC_TRAIN"; return; }
  local prefix
  IFS=: read -ra prefixes <<<"${CMAKE_PREFIX_PATH:-}"
  for prefix in "${prefixes[@]}"; do
    [ -x "$prefix/lib/rltsc_agent/rltsc_train" ] && { echo "$prefix/lib/rltsc_agent/rltsc_train"; return; }
  done
  echo "$ROOT/build/devel/lib/rltsc_agent/rltsc_train"
}
TRAIN="$(find_trainer)"
RUNS="${RLTSC_EVIDENCE_RUNS:-$ROOT/runs}"
PUBLISH="${RLTSC_EVIDENCE_PUBLISH:-$ROOT/docs/evidence}"
usage="usage: tools/evidence.sh [status|publish] RUNLIST [NAME ...] [key=value ...]"
action=run
if [ "${1:-}" = status ] || [ "${1:-}" = publish ]; then
  action="$1"
  shift
fi
[ $# -ge 1 ] || { echo "$usage" >&2; exit 2; }
list="$1"
shift
[ -f "$list" ] || { echo "evidence: run list '$list' does not exist" >&2; exit 1; }

picks=()
extra=()  # key=value settings from the command line, after each run's own
for word in "$@"; do
  if [[ "$word" == *=* ]]; then extra+=("$word"); else picks+=("$word"); fi
done
[ "$action" != run ] && [ ${#extra[@]} -gt 0 ] && { echo "evidence: $action takes no settings (${extra[*]})" >&2; exit 2; }
selected() {  # selected NAME: whether the command line picks this run
  [ ${#picks[@]} -eq 0 ] || [[ " ${picks[*]} " == *" $1 "* ]]
}
# A picked NAME that the list lacks would otherwise do nothing, silently.
names="$(awk '$1 !~ /^#/ && NF { print $1 }' "$list")"
for pick in "${picks[@]}"; do
  grep -qxF -- "$pick" <<<"$names" && continue
  hint=""
  [ -f "$pick" ] && hint=" ('$pick' is a file: give one run list per call)"
  echo "evidence: no run named '$pick' in $list$hint" >&2
  exit 2
done

whole_rows() {  # whole_rows FILE: its lines, less a last one still being written (no newline yet)
  if [ -n "$(tail -c 1 "$1")" ]; then head -n -1 "$1"; else cat "$1"; fi
}

copy_whole_lines() {  # copy_whole_lines FROM TO: FROM as it is now, without a row still being written
  local snapshot="$2.partial"
  cp "$1" "$snapshot"
  whole_rows "$snapshot" >"$snapshot.whole" && mv "$snapshot.whole" "$2" && rm -f "$snapshot"
}

publish() {  # copies a run's logs beside the evidence, under its name
  local name="$1" dir="$RUNS/$1"
  mkdir -p "$PUBLISH"
  for file in config.yaml eval.csv train.csv eval_levels.csv; do
    if [ -f "$dir/$file" ]; then copy_whole_lines "$dir/$file" "$PUBLISH/${name}_${file}"; fi
  done
  return 0
}

last_row() {  # last_row CSV: its last data row, or nothing
  [ -f "$1" ] && [ "$(wc -l <"$1")" -gt 1 ] && tail -n 1 "$1"
  return 0
}

target_steps() {  # target_steps SETTINGS: the run's env_steps (its last setting wins)
  grep -oE '(^| )env_steps=[0-9]+' <<<"$1" | tail -n 1 | cut -d= -f2
}

evaluation_of() {  # evaluation_of EVAL_CSV: "mean +- std at steps" of its last row, or nothing
  last_row "$1" | awk -F, '{printf "%.1f +- %.1f at %d", $2, $3, $1}'
}

last_train_steps() {  # last_train_steps TRAIN_CSV: env steps of its last whole row, or nothing
  [ -f "$1" ] || return 0
  local rows
  rows="$(whole_rows "$1")"
  [ "$(wc -l <<<"$rows")" -gt 1 ] && tail -n 1 <<<"$rows" | cut -d, -f1
  return 0
}

publish_now() {  # publish_now NAME: the publish action, for a run in any state
  local name="$1" dir="$RUNS/$1" here there
  here="$(last_train_steps "$dir/train.csv")"
  there="$(last_train_steps "$PUBLISH/${name}_train.csv")"
  if [ -z "$here" ]; then
    echo "evidence: $name has no logs here, nothing published"
  elif [ -n "$there" ] && [ "$there" -gt "$here" ]; then
    # another machine's attempt, or an older copy of runs/: never a shorter curve over a longer one
    echo "evidence: $name not published: docs' ${name}_train.csv reaches $there env steps, the logs here $here"
  else
    publish "$name"
    echo "evidence: $name published (logged to $here env steps)"
  fi
}

published_steps() {  # published_steps NAME: env steps of its last published evaluation, or nothing
  last_row "$PUBLISH/$1_eval.csv" | cut -d, -f1
}

next_attempt() {  # next_attempt NAME: the first N with no published NAME_attemptN_* yet
  local n=1
  while compgen -G "$PUBLISH/$1_attempt${n}_*" >/dev/null; do n=$((n + 1)); done
  echo "$n"
}

earlier_attempts() {  # earlier_attempts NAME: "; earlier attempts: ..." for status, or nothing
  local n last list=""
  last=$(($(next_attempt "$1") - 1))
  for ((n = 1; n <= last; n++)); do
    list+="${list:+, }attempt$n $(evaluation_of "$PUBLISH/${1}_attempt${n}_eval.csv")"
  done
  [ -z "$list" ] || echo "; earlier attempts (published as ${1}_attemptN_*): $list"
}

keep_earlier_attempt() {  # keep_earlier_attempt NAME: moves published logs aside before a fresh start
  # A fresh start publishes under the same name when it stops; without this an
  # earlier attempt's longer logs (its checkpoint lost with a machine) would be
  # overwritten by a shorter curve.
  local name="$1" n file reached found=0
  for file in config.yaml eval.csv train.csv eval_levels.csv; do
    [ -f "$PUBLISH/${name}_${file}" ] && found=1
  done
  [ "$found" -eq 1 ] || return 0
  reached="$(published_steps "$name")"
  n="$(next_attempt "$name")"
  for file in config.yaml eval.csv train.csv eval_levels.csv; do
    if [ -f "$PUBLISH/${name}_${file}" ]; then mv "$PUBLISH/${name}_${file}" "$PUBLISH/${name}_attempt${n}_${file}"; fi
  done
  echo "evidence: $name's earlier published logs (to ${reached:-no evaluation} env steps) kept as ${name}_attempt${n}_*"
}

finished_elsewhere() {  # finished_elsewhere NAME SETTINGS: no checkpoint here, published logs complete
  local dir="$RUNS/$1" target published
  target="$(target_steps "$2")"
  published="$(published_steps "$1")"
  [ ! -f "$dir/checkpoint/trainer.state" ] && [ -n "$target" ] && [ -n "$published" ] &&
    [ "$published" -ge "$target" ]
}

running_pid() {  # running_pid DIR: the pid of a trainer writing into DIR, or nothing
  pgrep -f -- "output_dir=$1( |\$)" | head -n 1 || true
}

describe() {  # describe NAME SETTINGS: the status line of one run
  local name="$1" settings="$2" dir="$RUNS/$1" target evaluation train pid state published
  target="$(target_steps "$settings")"
  evaluation="$(evaluation_of "$dir/eval.csv")"
  published="$(published_steps "$name")"
  train="$(last_row "$dir/train.csv" | cut -d, -f1)"
  pid="$(running_pid "$dir")"
  if [ -f "$dir/learner.pt" ]; then
    state="finished: ${evaluation:-no evaluation logged}"
  elif [ -n "$pid" ]; then
    state="running (pid $pid): ${train:-0} / ${target:-?} env steps; last evaluation ${evaluation:-none yet}"
  elif finished_elsewhere "$name" "$settings"; then
    state="finished on another machine (published logs): $(evaluation_of "$PUBLISH/${name}_eval.csv")"
  elif [ -f "$dir/checkpoint/trainer.state" ]; then
    state="stopped: checkpoint of $(date -u -r "$dir/checkpoint/trainer.state" '+%F %H:%M UTC'), logged to ${train:-0} / ${target:-?} env steps; last evaluation ${evaluation:-none}; resumes from the checkpoint"
  elif [ -d "$dir" ]; then
    state="stopped without a checkpoint (starts afresh)"
  elif [ -n "$published" ]; then
    state="not started here: published logs reach $published / ${target:-?} env steps, their checkpoint is not on this machine (starts afresh, keeping them as ${name}_attempt$(next_attempt "$name")_*)"
  else
    state="not started"
  fi
  printf '%-40s %s%s\n' "$name" "$state" "$(earlier_attempts "$name")"
}

# Everything above defines; main runs once bash has read the whole file, so
# that editing this script while a list runs cannot change the running one.
main() {
  stopped=0
  failed=()
  trap 'stopped=1' INT TERM
  [ "$action" = run ] && [ ! -x "$TRAIN" ] && { echo "evidence: $TRAIN is not built (./rltsc.sh build)" >&2; exit 1; }
  while read -r name settings; do
    [[ -z "$name" || "$name" == \#* ]] && continue
    selected "$name" || continue
    if [ "$action" = status ]; then
      describe "$name" "$settings"
      continue
    fi
    if [ "$action" = publish ]; then
      publish_now "$name"
      continue
    fi
    dir="$RUNS/$name"
    if [ -f "$dir/learner.pt" ]; then
      echo "evidence: $name finished, skipped"
      publish "$name"
      continue
    fi
    # A second list (or a hand-started trainer) on the same run would write
    # the same checkpoint from two processes.
    pid="$(running_pid "$dir")"
    if [ -n "$pid" ]; then
      echo "evidence: $name is running in another process (pid $pid), skipped"
      continue
    fi
    if finished_elsewhere "$name" "$settings"; then
      echo "evidence: $name finished on another machine (published logs reach $(published_steps "$name") env steps), skipped"
      continue
    fi
    resume=()
    if [ -f "$dir/checkpoint/trainer.state" ]; then
      resume=(resume="$dir/checkpoint")
    else
      keep_earlier_attempt "$name"
    fi
    mkdir -p "$dir"
    echo "evidence: $name ${resume[*]:-(fresh)}${extra[*]:+ ${extra[*]}} $(date -Is)" | tee -a "$dir.log"
    # shellcheck disable=SC2086  # settings are words by design
    "$TRAIN" $settings "${extra[@]}" output_dir="$dir" "${resume[@]}" >>"$dir.log" 2>&1 &
    child=$!
    status=0
    while true; do
      wait "$child" && status=0 || status=$?
      # a trap interrupts the wait, not the run: pass it on, wait for the checkpoint
      if [ "$stopped" -eq 1 ] && kill -0 "$child" 2>/dev/null; then kill -INT "$child" 2>/dev/null || true; else break; fi
    done
    publish "$name"
    [ "$stopped" -eq 1 ] && { echo "evidence: stopped during $name"; exit 130; }
    if [ "$status" -ne 0 ]; then
      echo "evidence: $name failed (exit $status), see $dir.log"
      failed+=("$name")
    fi
  done <"$list"
  [ ${#failed[@]} -eq 0 ] || { echo "evidence: ${#failed[@]} run(s) failed: ${failed[*]}"; exit 1; }
}

main; exit $?  # one line: read whole before main runs
