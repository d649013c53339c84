#!/usr/bin/env bash
# A one-node Slurm from Debian's packages (slurm-wlm), a sweep through it with `cranegen sweep --cluster slurm`,
# and the same sweep on a LocalCluster: the two tables must hold the same results (issue 24).
#
#   bash benchmarks/slurm_sweep.sh            # as root on a Debian machine; installs slurmctld, slurmd, munge
#
# Everything Slurm writes stays in one temporary folder ($WORK): its configuration (SLURM_CONF), state, spool,
# logs and pid files; the daemons it starts are stopped at the end.  The check of the tables is
# tests/study/test_slurm.py, which runs only against a Slurm that answers (so `make test` skips it here).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=${PY:-$ROOT/.venv/bin/python}
WORK=${WORK:-$(mktemp -d /tmp/cranegen-slurm.XXXXXX)}
export CRANEGEN_CACHE=${CRANEGEN_CACHE:-$ROOT/.venv/cranegen-cache}

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
    echo "slurm_sweep: needs slurmctld, slurmd and munge (apt-get install slurmctld slurmd munge as root)" >&2
    exit 2
  fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurmctld slurmd munge slurm-client >/dev/null
fi

host=$(hostname -s)
cpus=$(nproc)
mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))
mkdir -p "$WORK/state" "$WORK/spool" "$WORK/munge" "$WORK/logs"
cat > "$WORK/slurm.conf" <<CONF
ClusterName=cranegen
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$WORK/slurm.conf

# munge: its own socket and key in $WORK (the machine's munge, if any, is left alone)
dd if=/dev/urandom bs=1 count=1024 of="$WORK/munge/munge.key" 2>/dev/null
chmod 400 "$WORK/munge/munge.key"
munged --force --key-file="$WORK/munge/munge.key" --socket="$WORK/munge/socket" \
       --pid-file="$WORK/munge/munged.pid" --log-file="$WORK/munge/munged.log" --seed-file="$WORK/munge/seed"
# Slurm finds that socket through its AuthInfo
sed -i "s|^AuthType=auth/munge|AuthType=auth/munge\nAuthInfo=socket=$WORK/munge/socket|" "$WORK/slurm.conf"

cleanup() {
  for f in "$WORK/slurmd.pid" "$WORK/slurmctld.pid" "$WORK/munge/munged.pid"; do
    [ -f "$f" ] && kill "$(cat "$f")" 2>/dev/null || true
  done
}
trap cleanup EXIT

slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -q idle; then break; fi
  sleep 1
done
sinfo

export CRANEGEN_SLURM_OUT=$WORK/sweep
"$PY" -m pytest -q -p no:xdist "$ROOT/tests/study/test_slurm.py" -rs
