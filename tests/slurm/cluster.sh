#!/bin/bash
# A private single-node Slurm cluster on this machine, for tests.
#
#   tests/slurm/cluster.sh start DIR   # then: export SLURM_CONF=DIR/slurm.conf
#   tests/slurm/cluster.sh stop DIR
#
# start: installs slurm-wlm and munge with apt-get when they are missing (exit 77 when they
# cannot be installed), writes DIR/slurm.conf (node name from `hostname -s`, CPUs from
# nproc, RealMemory below the free memory, free ports), starts munged (its own key and
# socket), slurmctld and slurmd with their state, logs and pid files in DIR, and waits for
# the node to be idle. Nothing outside DIR is configured: /etc/slurm and /etc/munge are not
# used, every Slurm command must see SLURM_CONF=DIR/slurm.conf.
# stop: cancels the cluster's jobs, then stops slurmd, slurmctld and munged by the pids in
# their pid files (never by name) and waits for them to end. Safe to call at any point of a
# failed start, and twice.
# Needs root (slurmd runs jobs as their users). Debian 12: Slurm 22.05, munge 0.5.15.
set -u

say() { echo "cluster.sh: $*" >&2; }

install_packages() {
  local missing=() p
  for p in slurm-wlm munge; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  if ! command -v apt-get >/dev/null; then
    say "SKIP: ${missing[*]} missing and no apt-get to install them"
    return 77
  fi
  say "installing ${missing[*]}"
  if ! { DEBIAN_FRONTEND=noninteractive apt-get update -qq &&
         DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
           "${missing[@]}"; } >&2; then
    say "SKIP: cannot install ${missing[*]} with apt-get (no network or no such packages?)"
    return 77
  fi
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])' 2>/dev/null ||
    echo $((20000 + RANDOM % 20000))
}

# The pid in FILE when it is alive and runs the program NAME (a pid file can outlive its
# daemon and its pid be reused): checked, never used to find processes.
live_pid() {
  local file=$1 name=$2 pid
  [ -f "$file" ] || return 1
  pid=$(tr -dc 0-9 <"$file")
  [ -n "$pid" ] && [ -r "/proc/$pid/comm" ] && [ "$(cat "/proc/$pid/comm")" = "$name" ] && echo "$pid"
}

stop_daemon() {
  local file=$1 name=$2 pid i
  pid=$(live_pid "$file" "$name") || return 0
  kill -TERM "$pid" 2>/dev/null
  for ((i = 0; i < 100; i++)); do
    [ -d "/proc/$pid" ] || { say "stopped $name ($pid)"; return 0; }
    sleep 0.1
  done
  say "$name ($pid) did not stop on TERM within 10 s: KILL"
  kill -KILL "$pid" 2>/dev/null
  sleep 0.5
}

start() {
  local dir=$1
  [ "$(id -u)" -eq 0 ] || { say "needs root"; return 1; }
  install_packages || return $?
  mkdir -p "$dir"/{state,spool,munge} || return 1
  chmod 700 "$dir" "$dir/munge"
  dir=$(cd "$dir" && pwd)
  local host cpus mem ctld_port slurmd_port
  host=$(hostname -s)
  cpus=$(nproc)
  # RealMemory [MiB]: 80 % of the memory available now, at least 100.
  mem=$(awk '/^MemAvailable:/ { m = int($2 / 1024 * 0.8); print (m < 100 ? 100 : m) }' /proc/meminfo)
  ctld_port=$(free_port)
  slurmd_port=$(free_port)
  [ "$slurmd_port" != "$ctld_port" ] || slurmd_port=$((ctld_port + 1))

  # munged of our own: private key, socket, pid and log file.
  head -c 1024 /dev/urandom >"$dir/munge/munge.key"
  chmod 400 "$dir/munge/munge.key"
  munged --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
    --seed-file="$dir/munge/munged.seed" || { say "munged did not start"; return 1; }

  cat >"$dir/slurm.conf" <<CONF
# A private single-node cluster for cyclo's tests (tests/slurm/cluster.sh).
ClusterName=cyclotest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
MailProg=/bin/true
MinJobAge=600
SlurmdParameters=config_overrides
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$dir/slurm.conf
  if ! munge -n --socket="$dir/munge/munge.socket" | unmunge --socket="$dir/munge/munge.socket" >/dev/null; then
    say "munge does not work"; return 1
  fi
  slurmctld || { say "slurmctld did not start; $dir/slurmctld.log:"; tail -20 "$dir/slurmctld.log" >&2; return 1; }
  slurmd || { say "slurmd did not start; $dir/slurmd.log:"; tail -20 "$dir/slurmd.log" >&2; return 1; }
  local i state
  for ((i = 0; i < 120; i++)); do
    state=$(sinfo -h -N -n "$host" -o %t 2>/dev/null)
    [ "$state" = idle ] && { say "node $host idle ($cpus CPUs, ${mem} MiB), SLURM_CONF=$SLURM_CONF"; return 0; }
    sleep 0.5
  done
  say "node $host not idle after 60 s (state: ${state:-none}); logs in $dir"
  tail -20 "$dir/slurmctld.log" "$dir/slurmd.log" >&2
  return 1
}

stop() {
  local dir=$1
  [ -d "$dir" ] || return 0
  dir=$(cd "$dir" && pwd)
  export SLURM_CONF=$dir/slurm.conf
  if live_pid "$dir/slurmctld.pid" slurmctld >/dev/null; then
    # Cancel what is left (a failed test) and let slurmd end the jobs' processes.
    local jobs i
    jobs=$(squeue -h -o %A 2>/dev/null | sort -u)
    if [ -n "$jobs" ]; then
      say "cancelling jobs" $jobs
      # shellcheck disable=SC2086
      scancel $jobs 2>/dev/null
      for ((i = 0; i < 60; i++)); do
        [ -z "$(squeue -h -o %A 2>/dev/null)" ] && break
        sleep 0.5
      done
    fi
  fi
  stop_daemon "$dir/slurmd.pid" slurmd
  stop_daemon "$dir/slurmctld.pid" slurmctld
  stop_daemon "$dir/munge/munged.pid" munged
}

case "${1:-}" in
  start) [ $# -eq 2 ] || { say "usage: cluster.sh start DIR"; exit 2; }; start "$2" ;;
  stop) [ $# -eq 2 ] || { say "usage: cluster.sh stop DIR"; exit 2; }; stop "$2" ;;
  *) say "usage: cluster.sh start DIR | cluster.sh stop DIR"; exit 2 ;;
esac
