#!/usr/bin/env bash
# A private single-node Slurm cluster for the tests (tests/slurm_cluster.py).
#
#   cluster.sh start DIR    install slurm-wlm + munge with apt if absent, write DIR/slurm.conf,
#                           start munged, slurmctld and slurmd on it, wait until the node is
#                           idle, print `export SLURM_CONF=DIR/slurm.conf`; a watchdog stops the
#                           cluster when its owner (CLUSTER_OWNER_PID) exits, however it exits
#   cluster.sh stop DIR     cancel its jobs, `scontrol shutdown`, stop its munged: no daemon left
#   cluster.sh status DIR   print the daemons and the node state; exit 0 only if it is usable
#   cluster.sh install DIR  only install slurm-wlm + munge with apt if absent (apt's log in DIR)
#
# Everything belongs to DIR: config, state, spool, logs, a fresh munge key, and ports chosen
# per DIR; munged listens on its own socket (/run/sphcore-slurm-<hash of DIR>/munge.socket,
# since munged wants a world-traversable socket directory and DIR may be private). A system
# Slurm or munged on the machine is not touched. The daemons run as root: run this as root,
# or as a user with passwordless sudo (it re-runs itself with `sudo -n`).
#
# Exit status: 0 ok; 1 status: not running; 2 usage; 3 Slurm cannot be installed or run
# here (not root and no sudo, no apt-get, apt failed); 4 the cluster did not come up (the
# logs are printed), or the default config location is taken (see link_conf).
set -euo pipefail

export PATH=$PATH:/usr/sbin:/sbin   # the daemons live there; a CI PATH may lack it
MARK="# written by sphcore tests/slurm/cluster.sh"
PARTITION=debug
WAIT_S=${CLUSTER_WAIT_S:-60}

die() { local rc=$1; shift; echo "cluster.sh: $*" >&2; exit "$rc"; }
log() { echo "cluster.sh: $*" >&2; }

usage() { die 2 "usage: cluster.sh start|stop|status|install DIR"; }

[[ $# -eq 2 ]] || usage
CMD=$1
case $CMD in start|stop|status|install) ;; *) usage ;; esac
# not root: go on through passwordless sudo if there is one (a CI runner's user); the
# folder is given back to that user at stop
# the process the cluster is for (the test session; else whoever called this): a cluster
# whose owner is gone is a leftover that the next start may stop
OWNER_PID=${CLUSTER_OWNER_PID:-$PPID}
if [[ $(id -u) != 0 ]]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        exec sudo -n CLUSTER_WAIT_S="$WAIT_S" CLUSTER_OWNER="$(id -u):$(id -g)" \
            CLUSTER_OWNER_PID="$OWNER_PID" bash "${BASH_SOURCE[0]}" "$@"
    fi
    [[ $CMD != start && $CMD != install ]] || die 3 "cannot run Slurm here: not root and no passwordless sudo"
fi
OWNER=${CLUSTER_OWNER:-}
mkdir -p "$2" 2>/dev/null || die 2 "cannot create $2"
DIR=$(cd "$2" && pwd -P)
CONF=$DIR/slurm.conf
HASH=$(printf %s "$DIR" | cksum | cut -d' ' -f1)
RUNBASE=/run; [[ -d /run && -w /run ]] || RUNBASE=/tmp
MUNGE_RUN=$RUNBASE/sphcore-slurm-$HASH
SOCKET=$MUNGE_RUN/munge.socket
NODE=$(hostname -s 2>/dev/null || cut -d. -f1 /proc/sys/kernel/hostname)
export SLURM_CONF=$CONF

# --- processes ---------------------------------------------------------------------------

alive() {  # a live process (zombies do not count: a container's init may not reap them)
    [[ -n ${1:-} ]] && kill -0 "$1" 2>/dev/null || return 1
    local stat
    stat=$(cat "/proc/$1/stat" 2>/dev/null) || return 1
    stat=${stat##*) }
    [[ ${stat:0:1} != Z ]]
}
pid_of() { [[ -s $1 ]] && tr -dc 0-9 <"$1" || true; }
ctld_pid() { pid_of "$DIR/run/slurmctld.pid"; }
slurmd_pid() { pid_of "$DIR/run/slurmd.pid"; }
munged_pid() { pid_of "$MUNGE_RUN/munged.pid"; }

daemon_pids() {  # every slurmctld, slurmd and munged (no pgrep: procps may be absent)
    local f comm
    for f in /proc/[0-9]*/comm; do
        comm=$(cat "$f" 2>/dev/null) || continue
        case $comm in slurmctld|slurmd|munged) f=${f#/proc/}; echo "${f%/comm}" ;; esac
    done
}

# pids of our daemons (by command line) whose DIR is the given one, or whose DIR is gone
# (a test run that crashed and had its temporary folder removed)
ours() {
    local want=$1 pid cmd
    for pid in $(daemon_pids); do
        cmd=$(tr '\0' ' ' 2>/dev/null <"/proc/$pid/cmdline") || continue
        case $cmd in
            *" -f "*/slurm.conf*)
                local conf=${cmd#* -f }; conf=${conf%% *}
                if [[ $want == stale ]]; then
                    [[ -e $conf ]] || echo "$pid"
                elif [[ $conf == "$CONF" ]]; then echo "$pid"; fi ;;
            *--socket=*/sphcore-slurm-*/munge.socket*)
                local sock=${cmd#*--socket=}; sock=${sock%% *}
                local key=${cmd#*--key-file=}; key=${key%% *}
                if [[ $want == stale ]]; then
                    [[ -e $key ]] || echo "$pid"
                elif [[ $sock == "$SOCKET" ]]; then echo "$pid"; fi ;;
        esac
    done
}

stop_pids() {  # TERM, wait up to 10 s, then KILL
    local pids=("$@") i p left
    [[ ${#pids[@]} -gt 0 ]] || return 0
    kill -TERM "${pids[@]}" 2>/dev/null || true
    for i in $(seq 1 50); do
        left=0
        for p in "${pids[@]}"; do alive "$p" && left=1; done
        [[ $left == 0 ]] && return 0
        sleep 0.2
    done
    kill -KILL "${pids[@]}" 2>/dev/null || true
}

node_state() {  # idle, mixed, down*, ... or empty when slurmctld does not answer
    [[ -s $CONF ]] || return 0
    timeout 10 sinfo -h -N -n "$NODE" -o %T 2>/dev/null | head -n1 || true
}

# --- install -----------------------------------------------------------------------------

have_slurm() {
    local b
    for b in slurmctld slurmd sinfo sbatch squeue scontrol scancel srun munged munge; do
        command -v "$b" >/dev/null 2>&1 || return 1
    done
}

install_slurm() {
    have_slurm && return 0
    command -v apt-get >/dev/null 2>&1 || die 3 "cannot install slurm-wlm and munge: no apt-get here"
    log "installing slurm-wlm and munge with apt-get"
    local t0=$SECONDS aptlog=$DIR/apt.log
    export DEBIAN_FRONTEND=noninteractive
    if ! { apt-get -o DPkg::Lock::Timeout=120 update -q &&
           apt-get -o DPkg::Lock::Timeout=120 install -y -q --no-install-recommends slurm-wlm munge
         } >"$aptlog" 2>&1; then
        die 3 "cannot install slurm-wlm and munge: apt-get failed ($(tail -n1 "$aptlog"))"
    fi
    have_slurm || die 3 "cannot install slurm-wlm and munge: commands still missing after apt-get"
    log "installed in $((SECONDS - t0)) s"
}

# --- config ------------------------------------------------------------------------------

port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

pick_ports() {  # two consecutive free ports, starting from a place fixed by DIR
    local p=$((20000 + (HASH % 10000) * 2)) i
    for i in $(seq 1 100); do
        if port_free "$p" && port_free $((p + 1)); then echo "$p"; return 0; fi
        p=$((p + 2)); [[ $p -lt 40000 ]] || p=20000
    done
    die 4 "no free port pair found"
}

write_config() {
    local cpus mem_kb mem port
    cpus=$(nproc)
    mem_kb=$(awk '/^MemTotal:/ {print $2}' /proc/meminfo)
    mem=$((mem_kb / 1024 * 8 / 10))          # 80 % of the machine, in MB
    [[ $mem -ge 500 ]] || mem=500
    port=$(pick_ports)
    mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log" "$DIR/run" "$DIR/munge"
    chmod 700 "$DIR/munge"
    if [[ ! -s $DIR/munge/munge.key ]]; then
        (umask 077; head -c 1024 /dev/urandom >"$DIR/munge/munge.key")
    fi
    chmod 400 "$DIR/munge/munge.key"
    cat >"$CONF.new" <<EOF
$MARK
# A single-node test cluster without accounting (sacct does not work: query jobs with squeue).
ClusterName=sphcore-test
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
# finished jobs stay visible to 'squeue --states=all' for an hour (the slurm executor
# plugin reads their final state there; it needs MinJobAge >= 3x its first-check delay)
MinJobAge=3600
KillWait=5
MailProg=/bin/true
InactiveLimit=0
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    mv "$CONF.new" "$CONF"
}

# snakemake-executor-plugin-slurm-jobstep 0.6.1 drops every SLURM_* variable but the job's
# ids (SLURM_CONF too) before the srun it runs inside each Slurm job; srun then reads
# /etc/slurm/slurm.conf, else /run/slurm/conf/slurm.conf (where a configless slurmd keeps
# its config). So this cluster's config is linked there while it runs.
LINK_DIR=/run/slurm/conf
LINK=$LINK_DIR/slurm.conf

conf_in_use() {  # a running slurmctld or slurmd of ours reads this config
    local pid cmd
    for pid in $(daemon_pids); do
        cmd=$(tr '\0' ' ' 2>/dev/null <"/proc/$pid/cmdline") || continue
        [[ $cmd == *" -f $1 "* || $cmd == *" -f $1" ]] && return 0
    done
    return 1
}

link_conf() {
    [[ ! -e /etc/slurm/slurm.conf ]] ||
        die 4 "/etc/slurm/slurm.conf exists (a system Slurm): srun inside the test jobs would use it"
    if [[ -L $LINK_DIR ]]; then
        [[ -e $LINK_DIR ]] && die 4 "$LINK_DIR is a link to $(readlink "$LINK_DIR") (a configless slurmd?)"
        rm -f "$LINK_DIR"
    fi
    if [[ -e $LINK || -L $LINK ]]; then
        local target
        target=$(readlink "$LINK" || true)
        if [[ $target != "$CONF" ]]; then
            [[ -n $target ]] || die 4 "$LINK is not a link of ours"
            if [[ -e $target ]]; then
                grep -qxF "$MARK" "$target" || die 4 "$LINK links to $target, not a test cluster's"
                if conf_in_use "$target"; then
                    local other owner
                    other=$(dirname "$target")
                    owner=$(pid_of "$other/run/owner")
                    ! alive "$owner" || die 4 "another test cluster is running for pid $owner:" \
                        "stop it with: $0 stop $other"
                    log "stopping the test cluster left in $other (its owner ${owner:-?} is gone)"
                    CLUSTER_OWNER= bash "${BASH_SOURCE[0]}" stop "$other" || true
                fi
            fi
        fi
    fi
    mkdir -p "$LINK_DIR"
    ln -sfn "$CONF" "$LINK"
}

unlink_conf() {
    if [[ -L $LINK && $(readlink "$LINK") == "$CONF" ]]; then
        rm -f "$LINK"
        rmdir "$LINK_DIR" "${LINK_DIR%/conf}" 2>/dev/null || true
    fi
}

# --- daemons -----------------------------------------------------------------------------

start_munged() {
    if alive "$(munged_pid)" && munge -n -S "$SOCKET" | unmunge -S "$SOCKET" >/dev/null 2>&1; then
        return 0
    fi
    stop_pids $(ours mine | while read -r p; do
        [[ $(cat "/proc/$p/comm" 2>/dev/null) == munged ]] && echo "$p"; done)
    mkdir -p -m 0755 "$MUNGE_RUN"
    rm -f "$SOCKET" "$SOCKET.lock" "$MUNGE_RUN/munged.pid"
    munged --force --socket="$SOCKET" --key-file="$DIR/munge/munge.key" \
        --pid-file="$MUNGE_RUN/munged.pid" --log-file="$DIR/log/munged.log" \
        --seed-file="$DIR/munge/munged.seed" ||
        die 4 "munged did not start: $(tail -n3 "$DIR/log/munged.log" 2>/dev/null)"
    local i
    for i in $(seq 1 50); do
        munge -n -S "$SOCKET" | unmunge -S "$SOCKET" >/dev/null 2>&1 && return 0
        sleep 0.1
    done
    die 4 "munged does not answer on $SOCKET"
}

failed() {  # print the logs and give up
    local f
    for f in "$DIR"/log/slurmctld.log "$DIR"/log/slurmd.log "$DIR"/log/munged.log; do
        [[ -s $f ]] && { echo "--- $f (last lines)"; tail -n 15 "$f"; } >&2
    done
    die 4 "$*"
}

start() {
    install_slurm
    local state=""
    if [[ -s $CONF ]] && alive "$(ctld_pid)" && alive "$(slurmd_pid)"; then state=$(node_state); fi
    if [[ $state =~ ^(idle|mixed|allocated|completing)$ ]]; then
        link_conf
        echo "$OWNER_PID" >"$DIR/run/owner"
        start_watchdog
        log "already running (node $state)"
        echo "export SLURM_CONF=$CONF"
        return 0
    fi
    # leftovers: this DIR's daemons in a bad state, and daemons of removed test folders
    stop_cluster quiet
    local stale
    stale=$(ours stale)
    if [[ -n $stale ]]; then
        log "stopping daemons left by removed test clusters: $(echo $stale)"
        stop_pids $stale
        local d
        for d in "$RUNBASE"/sphcore-slurm-*; do
            [[ -d $d && ! -e $d/munge.socket ]] && rm -rf "$d"
        done
    fi
    write_config
    echo "$OWNER_PID" >"$DIR/run/owner"
    link_conf
    start_munged
    slurmctld -f "$CONF" || failed "slurmctld did not start"
    slurmd -f "$CONF" -N "$NODE" || failed "slurmd did not start"
    local t0=$SECONDS resumed=0
    while :; do
        state=$(node_state)
        case $state in
            idle) break ;;
            down|down\*|drain*|drained*|fail*)
                if [[ $resumed == 0 && $((SECONDS - t0)) -ge 5 ]]; then
                    scontrol update nodename="$NODE" state=resume >/dev/null 2>&1 || true
                    resumed=1
                fi ;;
        esac
        alive "$(ctld_pid)" || failed "slurmctld exited"
        [[ $((SECONDS - t0)) -lt $WAIT_S ]] || failed "node $NODE not idle after $WAIT_S s (state '${state}')"
        sleep 0.5
    done
    log "node $NODE idle ($(nproc) CPUs, partition $PARTITION) after $((SECONDS - t0)) s"
    start_watchdog
    echo "export SLURM_CONF=$CONF"
}

# A process of its own session (a kill of the owner's process group does not reach it) that
# stops this cluster once its owner is gone: the test session's end, a SIGKILL, a crash.
# It is started in the background, so it leaves the owner's session some time after the fork:
# start waits until it has (its file `watchdog.ready`), or a kill of the owner's group right
# after start, on a busy machine, could take the watchdog with it.
start_watchdog() {
    alive "$OWNER_PID" || return 0
    alive "$(pid_of "$DIR/run/watchdog.pid")" && return 0
    local ready=$DIR/run/watchdog.ready i
    rm -f "$ready"
    setsid bash -c '
        owner=$1; : >"$2"; shift 2
        while [[ -e /proc/$owner ]] && [[ $(cut -d")" -f2 /proc/$owner/stat 2>/dev/null | cut -c2) != Z ]]; do
            sleep 1
        done
        exec bash "$@"' watchdog "$OWNER_PID" "$ready" "${BASH_SOURCE[0]}" stop "$DIR" \
        </dev/null >>"$DIR/log/watchdog.log" 2>&1 &
    echo $! >"$DIR/run/watchdog.pid"
    for i in $(seq 1 $((10 * WAIT_S))); do
        [[ -e $ready ]] && return 0
        sleep 0.1
    done
    failed "the watchdog did not start within ${WAIT_S} s"
}

stop_cluster() {
    local quiet=${1:-} watchdog
    watchdog=$(pid_of "$DIR/run/watchdog.pid")
    if [[ -n $watchdog && $watchdog != $$ ]] && alive "$watchdog"; then kill "$watchdog" 2>/dev/null || true; fi
    rm -f "$DIR/run/watchdog.pid" "$DIR/run/watchdog.ready"
    if [[ -s $CONF ]] && alive "$(ctld_pid)"; then
        # cancel the jobs first: `scontrol shutdown` leaves running job steps alive
        if [[ -n $(timeout 10 squeue -h -o %i 2>/dev/null) ]]; then
            timeout 10 scancel --full --quiet --partition="$PARTITION" 2>/dev/null || true
            local i
            for i in $(seq 1 40); do
                [[ -z $(timeout 10 squeue -h -t running,completing,pending -o %i 2>/dev/null) ]] && break
                sleep 0.25
            done
        fi
        timeout 20 scontrol shutdown >/dev/null 2>&1 || true
        local i
        for i in $(seq 1 50); do
            alive "$(ctld_pid)" || alive "$(slurmd_pid)" || break
            sleep 0.2
        done
    fi
    local pids
    pids=$(ours mine)
    if [[ -n $pids ]]; then stop_pids $pids; fi
    rm -f "$DIR/run/slurmctld.pid" "$DIR/run/slurmd.pid"
    [[ -d $MUNGE_RUN ]] && rm -rf "$MUNGE_RUN"
    unlink_conf
    if [[ -n $OWNER && -z $quiet ]]; then chown -R "$OWNER" "$DIR" 2>/dev/null || true; fi
    [[ -n $quiet ]] || log "stopped"
}

status() {
    local c d m state
    c=$(ctld_pid); d=$(slurmd_pid); m=$(munged_pid)
    alive "$c" || c=""; alive "$d" || d=""; alive "$m" || m=""
    state=""
    [[ -n $c ]] && state=$(node_state)
    echo "slurmctld: ${c:-not running}"
    echo "slurmd: ${d:-not running}"
    echo "munged: ${m:-not running}"
    echo "node $NODE: ${state:-unknown}"
    if [[ -n $c && -n $d && -n $m && $state =~ ^(idle|mixed|allocated|completing)$ ]]; then
        echo "export SLURM_CONF=$CONF"
        return 0
    fi
    return 1
}

case $CMD in
    start) start ;;
    stop) if have_slurm; then stop_cluster; else log "Slurm not installed: nothing to stop"; fi ;;
    status) have_slurm || die 1 "Slurm not installed"; status ;;
    install) install_slurm ;;
esac
