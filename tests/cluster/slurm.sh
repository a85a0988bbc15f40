#!/usr/bin/env bash
# A real single-node SLURM cluster on this machine, for the cluster tests (make test-cluster).
#
#   bash tests/cluster/slurm.sh install   # Debian's packages (root; about 7 s)
#   bash tests/cluster/slurm.sh start     # munged, slurmctld, slurmd as plain daemons; waits until the node is idle
#                                         # (with no jobs: a killed run's saved state is removed; refused, exit 5,
#                                         # while this script's cluster runs here)
#   bash tests/cluster/slurm.sh stop      # stops the three daemons by the PIDs in their pid files
#   bash tests/cluster/slurm.sh check     # exit 0 when this machine can run it (root, packages installable)
#
# Everything the cluster writes (state, logs, pid files) is under $PICTUNE_SLURM_DIR (default
# /tmp/pictune-slurm); its slurm.conf goes where every client and job step looks for it,
# /etc/slurm/slurm.conf (srun inside a job does not see a SLURM_CONF of the submitting shell), and is
# refused if a slurm.conf that is not this script's is there already; `stop` removes it again.
# Made for machines without systemd or cgroups (containers, CI): see ../shared/CLUSTER.md for the
# facts this follows (no slurmdbd, so the executor plugin must query squeue, and finished jobs must
# stay visible to it: MinJobAge; proctrack/linuxproc and task/none without cgroups).
set -euo pipefail

DIR=${PICTUNE_SLURM_DIR:-/tmp/pictune-slurm}
CONF=/etc/slurm/slurm.conf
MARK="# pictune test cluster (tests/cluster/slurm.sh)"
PACKAGES=(munge slurm-wlm slurmctld slurmd slurm-client)

# a process that runs (kill -0 also succeeds for a killed one its parent has not reaped yet)
alive() {
    kill -0 "$1" 2>/dev/null && [ "$(ps -o stat= -p "$1" 2>/dev/null | cut -c1)" != Z ]
}

need_root() {
    if [ "$(id -u)" != 0 ]; then
        echo "slurm.sh: must run as root (it starts munged, slurmctld and slurmd)" >&2
        exit 3
    fi
}

install() {
    need_root
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null \
        && command -v sbatch >/dev/null; then
        return 0
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q "${PACKAGES[@]}" >/dev/null 2>&1 \
        || { apt-get update -q >/dev/null && apt-get install -y -q "${PACKAGES[@]}" >/dev/null; }
}

check() {
    [ "$(id -u)" = 0 ] || { echo "not root"; return 1; }
    command -v apt-get >/dev/null || { echo "no apt-get (not a Debian machine)"; return 1; }
    if ! command -v slurmctld >/dev/null; then
        apt-get install -y -q --simulate "${PACKAGES[@]}" >/dev/null 2>&1 \
            || apt-get update -q >/dev/null 2>&1 \
            || { echo "Debian's package registry is not reachable"; return 1; }
    fi
    return 0
}

write_conf() {
    local host node
    host=$(hostname -s)
    # the node's name must resolve (slurmd looks itself up)
    getent hosts "$host" >/dev/null || echo "127.0.0.1 $host" >>/etc/hosts
    node=$(slurmd -C | head -n 1)  # NodeName=... CPUs=... RealMemory=...
    mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log" /etc/slurm
    if [ -f "$CONF" ] && ! grep -qF "$MARK" "$CONF"; then
        echo "slurm.sh: $CONF exists and is not this script's; refusing to replace a real cluster's config" >&2
        exit 4
    fi
    cat >"$CONF" <<EOF
$MARK
ClusterName=pictune
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
# no cgroups in containers: track processes by their parents, bind no tasks
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
# a job step above its memory request is killed (OUT_OF_MEMORY), as on a production cluster
JobAcctGatherParams=OverMemoryKill
JobAcctGatherFrequency=1
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
ReturnToService=2
# keep finished jobs visible to squeue well beyond the executor plugin's status polling
MinJobAge=600
SlurmctldTimeout=30
SlurmdTimeout=30
KillWait=5
$node State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
}

start() {
    need_root
    install
    # A cluster of this script's still running here (another make test-cluster) would share this
    # state: refuse rather than take it over.
    local name pid
    for name in slurmctld slurmd; do
        if [ -f "$DIR/$name.pid" ] && pid=$(cat "$DIR/$name.pid") && alive "$pid"; then
            echo "slurm.sh: a test cluster is already running ($name, pid $pid, state in $DIR);" \
                "'bash tests/cluster/slurm.sh stop' stops it" >&2
            exit 5
        fi
    done
    # Start from no jobs: a run killed before its stop left its jobs in the saved state and the
    # spool, and slurmctld recovered them as running, so the node stayed allocated ("mix") and
    # never became idle (CI failed so on 25 December after a killed run on the same machine).
    rm -rf "$DIR/state" "$DIR/spool" "$DIR"/*.pid
    write_conf
    # munge: its key from the package; the daemon as the munge user
    mkdir -p /run/munge && chown munge:munge /run/munge && chmod 0755 /run/munge
    if [ ! -s /etc/munge/munge.key ]; then
        (umask 077 && dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none)
        chown munge:munge /etc/munge/munge.key
    fi
    if ! { [ -f /run/munge/munged.pid ] && kill -0 "$(cat /run/munge/munged.pid)" 2>/dev/null; }; then
        runuser -u munge -- munged
    fi
    slurmctld -f "$CONF"
    slurmd -f "$CONF"
    for _ in $(seq 1 100); do
        if sinfo -h -o %T 2>/dev/null | grep -q idle; then
            echo "SLURM ready: $CONF ($(sinfo -h -o '%n %c CPUs %m MB %T'))"
            return 0
        fi
        sleep 0.2
    done
    echo "slurm.sh: the node did not become idle within 20 s; logs in $DIR/log" >&2
    sinfo >&2 || true
    tail -n 20 "$DIR"/log/*.log >&2 || true
    return 1
}

stop() {
    local pidfile pid
    for pidfile in "$DIR/slurmd.pid" "$DIR/slurmctld.pid" /run/munge/munged.pid; do
        [ -f "$pidfile" ] || continue
        pid=$(cat "$pidfile")
        if alive "$pid"; then
            kill "$pid"
            for _ in $(seq 1 50); do alive "$pid" || break; sleep 0.1; done
            alive "$pid" && kill -9 "$pid"
        fi
        rm -f "$pidfile"
    done
    if [ -f "$CONF" ] && grep -qF "$MARK" "$CONF"; then rm -f "$CONF"; fi
    echo "SLURM stopped"
}

case "${1:-}" in
    install) install ;;
    start) start ;;
    stop) stop ;;
    check) check ;;
    *) echo "usage: $0 install|start|stop|check" >&2; exit 2 ;;
esac
