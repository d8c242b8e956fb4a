#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, from Debian's slurm-wlm and munge:
# a munged with its own key and socket, slurmctld and slurmd on free
# unprivileged ports, state and logs in DIR. For trying rltsc_sweep's
# `submit --slurm` and for its test; not for production.
#
#   tools/slurm_cluster.sh start DIR   start it (installs slurmctld, slurmd, slurm-client, munge if missing);
#                                      then: export SLURM_CONF=DIR/slurm.conf
#   tools/slurm_cluster.sh stop DIR    stop the daemons
#
# No cgroups: proctrack/linuxproc follows a job's processes by parent pid and
# task/none binds nothing. Exit status 1 with the daemons' last log lines when
# one does not come up.
set -euo pipefail
action="${1:?usage: tools/slurm_cluster.sh start|stop DIR}"
dir="$(mkdir -p "${2:?usage: tools/slurm_cluster.sh start|stop DIR}" && cd "$2" && pwd)"
export SLURM_CONF="$dir/slurm.conf"

fail() {
  echo "slurm_cluster: $*" >&2
  for log in munged slurmctld slurmd; do
    [ -f "$dir/$log.log" ] && { echo "--- $dir/$log.log" >&2; tail -n 5 "$dir/$log.log" >&2; }
  done
  exit 1
}

free_port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

stop() {
  [ -f "$SLURM_CONF" ] || return 0
  for daemon in slurmd slurmctld munged; do
    local pid
    pid="$(cat "$dir/$daemon.pid" 2>/dev/null)" || continue
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    rm -f "$dir/$daemon.pid"
  done
}

start() {
  local missing=()
  for package in slurmctld slurmd slurm-client munge; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" \
      >/dev/null || fail "could not install ${missing[*]}"
  fi
  stop
  chmod 700 "$dir"
  mkdir -p "$dir/state" "$dir/spool"
  [ -f "$dir/munge.key" ] || { head -c 1024 /dev/urandom >"$dir/munge.key"; chmod 400 "$dir/munge.key"; }
  # --force: munged refuses root and a socket folder others cannot enter, both fine for this cluster.
  munged --force --key-file="$dir/munge.key" --socket="$dir/munge.socket" --pid-file="$dir/munged.pid" \
    --log-file="$dir/munged.log" --seed-file="$dir/munged.seed" || fail "munged did not start"
  local user node cpus
  user="$(id -un)"
  node="$(hostname -s)"
  cpus="$(nproc)"
  cat >"$SLURM_CONF" <<EOF
# Written by tools/slurm_cluster.sh: one node, this machine.
ClusterName=rltsc
SlurmctldHost=$node(127.0.0.1)
SlurmUser=$user
SlurmdUser=$user
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
AuthInfo=socket=$dir/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
KillWait=60
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  slurmctld -c -i || fail "slurmctld did not start"
  slurmd -N "$node" || fail "slurmd did not start"
  for _ in $(seq 100); do
    if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
      echo "slurm_cluster: up ($node, $cpus CPUs); export SLURM_CONF=$SLURM_CONF"
      return 0
    fi
    sleep 0.2
  done
  fail "the node did not become idle in 20 s"
}

case "$action" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: tools/slurm_cluster.sh start|stop DIR" >&2; exit 2 ;;
esac
