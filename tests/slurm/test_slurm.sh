#!/bin/bash
# End-to-end test of scripts/slurm/ on a real single-node Slurm started in a temporary directory.
#   tests/slurm/test_slurm.sh path/to/tumblegrasp SOURCE_DIR
# Starts munged (own key, socket, pid, log and seed files), slurmctld -D and slurmd -D with a
# generated slurm.conf (free ports, state/spool/log/pid files in the temporary directory), then:
#  1. a local unsharded `generate` of tests/cli/data/tiny_grid.yaml (the reference),
#  2. submit.sh with 2 shards; waits for the merge job; merged.db valid, complete (db coverage exit
#     0), equal entry for entry to the reference (db diff exit 0),
#  3. a second submission whose shard 1 is scancel'ed after its first node; the merge job reports the
#     missing nodes (exit 2, merge.status); resubmit.sh resubmits shard 1 only; the grid completes
#     and equals the reference,
#  4. scripts/nightly.sh --slurm: publishes a database equal to the reference; a rerun reports no
#     change and submits nothing.
# A trap stops every daemon it started (by PID: TERM, wait, KILL) and removes the temporary
# directory (the munge key with it), also on failure and on SIGTERM: ctest sends SIGTERM at its
# timeout (TIMEOUT_SIGNAL_NAME, CMake >= 3.27), and the script's own watchdog sends it to itself
# TG_SLURM_TEST_DEADLINE seconds (default 1400, below ctest's 1500) after the start, so daemons never
# outlive the test with an older ctest that would SIGKILL it. Exit 0 pass, 1 fail (also when a daemon
# cannot start as root: its log is printed at once), 77 skip (only when Slurm or munge is not
# installed or the test does not run as root).
set -uo pipefail

bin=${1:?usage: $0 path/to/tumblegrasp SOURCE_DIR}
src=${2:?usage: $0 path/to/tumblegrasp SOURCE_DIR}
bin=$(cd "$(dirname "$bin")" && pwd -P)/$(basename "$bin")
src=$(cd "$src" && pwd -P)
scenario=$src/tests/cli/data/tiny_grid.yaml
slurm_dir=$src/scripts/slurm
t0=$SECONDS

log() { echo "[slurm_test $((SECONDS - t0))s] $*"; }
tmp=$(mktemp -d /tmp/tg-slurm-test.XXXXXX)
munged_pid=""
chmod 755 "$tmp"   # munged runs as the munge user and must reach its own directories
pids=()

stop_daemons() {
  local p i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    p=${pids[i]}
    kill -TERM "$p" 2>/dev/null || continue
    for _ in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2>/dev/null || true
    wait "$p" 2>/dev/null || true
  done
  pids=()
  [[ -n "${watchdog_pid:-}" ]] && kill -TERM "$watchdog_pid" 2>/dev/null
  # munged runs under runuser/su (stopped above, which normally stops munged too); its own PID is
  # in its pid file.
  if [[ -n "${munged_pid:-}" ]] && kill -0 "$munged_pid" 2>/dev/null; then
    kill -TERM "$munged_pid" 2>/dev/null
    for _ in $(seq 1 50); do kill -0 "$munged_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$munged_pid" 2>/dev/null || true
  fi
}
dump_logs() {
  local f
  for f in "$tmp"/log/*.log "$tmp"/out*/logs/*.out; do
    [[ -f "$f" ]] || continue
    echo "----- $f (last 30 lines)"; tail -n 30 "$f"
  done
}
cleanup() {
  local rc=$?
  # Jobs first (their processes belong to slurmd's job steps), then the daemons.
  if [[ -n "${SLURM_CONF:-}" ]] && ((${#pids[@]})); then
    scancel --quiet --user=root 2>/dev/null || true
    for _ in $(seq 1 30); do
      [[ -z "$(squeue -h 2>/dev/null)" ]] && break
      sleep 1
    done
  fi
  [[ -n "${child_pid:-}" ]] && kill -TERM "$child_pid" 2>/dev/null
  stop_daemons
  # A job step that outlived the daemons would run the private copy of the binary: stop those.
  local p exe
  for p in /proc/[0-9]*; do
    exe=$(readlink "$p/exe" 2>/dev/null) || continue
    [[ "$exe" == "$tmp/tumblegrasp" || "$exe" == "$tmp/tumblegrasp (deleted)" ]] && kill -KILL "${p#/proc/}" 2>/dev/null
  done
  if ((rc != 0 && rc != 77)); then dump_logs >&2; fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'log "SIGTERM (timeout): stopping the daemons" >&2; exit 143' TERM
# The watchdog: SIGTERM to this script before ctest's own timeout (stopped by PID in stop_daemons).
( trap 'kill "$sleep_pid" 2>/dev/null; exit 0' TERM
  sleep "${TG_SLURM_TEST_DEADLINE:-1400}" & sleep_pid=$!
  wait "$sleep_pid" && kill -TERM $$ ) >/dev/null 2>&1 &
watchdog_pid=$!

fail() { log "FAIL: $*" >&2; exit 1; }
# Runs a long command in the background and waits for it: bash defers a trap until a foreground
# command ends, but `wait` returns at once on a trapped signal, so SIGTERM stops the test in time
# (cleanup then stops the command by its PID).
child_pid=""
interruptible() {
  "$@" &
  child_pid=$!
  wait "$child_pid"
  local rc=$?
  child_pid=""
  return "$rc"
}
skip() { log "SKIP: $*" >&2; exit 77; }

for c in munged slurmctld slurmd sbatch squeue scontrol scancel; do
  command -v "$c" >/dev/null || skip "$c is not installed (scripts/install-deps.sh installs slurmctld slurmd slurm-client munge)"
done
[[ $(id -u) == 0 ]] || skip "slurmd must run as root here (SlurmdUser=root); running as uid $(id -u)"
id munge >/dev/null 2>&1 || skip "no munge user (Debian's munge package creates it)"
# A private copy of the binary: the jobs and runs then never see a relink of the build tree midway.
for _ in $(seq 1 30); do
  [[ -x "$bin" ]] && cp "$bin" "$tmp/tumblegrasp" 2>/dev/null && "$tmp/tumblegrasp" --help >/dev/null 2>&1 && break
  rm -f "$tmp/tumblegrasp"; sleep 2
done
[[ -x "$tmp/tumblegrasp" ]] || fail "cannot copy $bin"
bin=$tmp/tumblegrasp

# ---- munge -------------------------------------------------------------------------------------
mkdir -p "$tmp/munge" "$tmp/munge-run" "$tmp/log" "$tmp/state" "$tmp/spool" "$tmp/run" || fail "mkdir in $tmp"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none || fail "writing the munge key"
chown -R munge:munge "$tmp/munge" "$tmp/munge-run" || fail "chown munge $tmp/munge"
chmod 700 "$tmp/munge" || fail "chmod $tmp/munge"
chmod 755 "$tmp/munge-run" || fail "chmod $tmp/munge-run"   # munged requires the socket's directory to be searchable by all
chmod 400 "$tmp/munge/munge.key" || fail "chmod the munge key"
socket=$tmp/munge-run/munge.socket
munge_cmd=(munged -F --socket="$socket" --key-file="$tmp/munge/munge.key" --pid-file="$tmp/munge-run/munged.pid"
           --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/munged.seed")
if command -v runuser >/dev/null; then
  runuser -u munge -- "${munge_cmd[@]}" >"$tmp/log/munged.stdout" 2>&1 &
else
  su -s /bin/sh munge -c "$(printf '%q ' "${munge_cmd[@]}")" >"$tmp/log/munged.stdout" 2>&1 &
fi
pids+=($!)
for _ in $(seq 1 50); do [[ -S "$socket" ]] && break; kill -0 "${pids[-1]}" 2>/dev/null || break; sleep 0.1; done
if [[ ! -S "$socket" ]]; then
  cat "$tmp/log/munged.stdout" "$tmp/munge/munged.log" >&2 2>/dev/null
  fail "munged did not start as root (log above)"
fi
munged_pid=$(cat "$tmp/munge-run/munged.pid" 2>/dev/null || true)
munge -S "$socket" -n </dev/null | unmunge -S "$socket" >/dev/null 2>&1 || fail "munge credential round trip failed on $socket"

# ---- slurm.conf ----------------------------------------------------------------------------------
read -r port_ctld port_d < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
[[ -n "${port_d:-}" ]] || fail "no free ports for slurmctld and slurmd"
cpus=$(nproc)
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=tgtest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
SlurmctldPort=$port_ctld
SlurmdPort=$port_d
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$tmp/log/jobcomp.txt
SchedulerParameters=sched_interval=1,bf_interval=1,sched_min_interval=100000
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
MinJobAge=3600
KillWait=10
NodeName=localhost CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
[[ -s "$SLURM_CONF" ]] || fail "cannot write $SLURM_CONF"

slurmctld -D -i -f "$SLURM_CONF" >"$tmp/log/slurmctld.stdout" 2>&1 &
ctld_pid=$!
pids+=("$ctld_pid")
slurmd -D -N localhost -f "$SLURM_CONF" >"$tmp/log/slurmd.stdout" 2>&1 &
slurmd_pid=$!
pids+=("$slurmd_pid")
daemon_failed() {  # NAME LOG: a daemon died: its log now, then fail
  tail -n 30 "$tmp/log/$1.log" "$tmp/log/$1.stdout" >&2 2>/dev/null
  fail "$1 could not start as root (it exited; its log above)"
}
up=0
start_wait=$SECONDS
while ((SECONDS - start_wait < 30)); do
  # The PIDs first: a daemon that died (e.g. slurmd without a cgroup file system) fails at once.
  kill -0 "$ctld_pid" 2>/dev/null || daemon_failed slurmctld
  kill -0 "$slurmd_pid" 2>/dev/null || daemon_failed slurmd
  if state=$(timeout 5 scontrol show node localhost 2>/dev/null | grep -o 'State=[A-Z+_]*'); then
    [[ "$state" == State=IDLE* ]] && { up=1; break; }
  fi
  sleep 0.5
done
if ((!up)); then
  tail -n 20 "$tmp"/log/slurmctld.log "$tmp"/log/slurmd.log "$tmp"/log/*.stdout >&2 2>/dev/null
  fail "slurmctld/slurmd did not bring node localhost to IDLE within 30 s (logs above; node: ${state:-none})"
fi
log "slurm up: slurmctld :$port_ctld, slurmd :$port_d, $cpus CPUs, munge $socket"

# ---- helpers -----------------------------------------------------------------------------------
job_state() {  # STATE of a job (first line for arrays), or GONE
  local s
  s=$(scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n 1)
  echo "${s#JobState=}"; [[ -n "$s" ]] || echo GONE
}
job_exit() { scontrol show job "$1" 2>/dev/null | grep -o ' ExitCode=[0-9]*:[0-9]*' | head -n 1 | sed 's/ ExitCode=//'; }
wait_job() {  # JOBID TIMEOUT_S: waits until the job is finished
  local id=$1 limit=$2 start=$SECONDS s
  while :; do
    s=$(job_state "$id")
    case "$s" in
      COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED|GONE) echo "$s"; return 0 ;;
    esac
    ((SECONDS - start < limit)) || { echo "TIMEOUT_WAITING($s)"; return 1; }
    sleep 2
  done
}
same_as_reference() {  # DB: db diff against the local unsharded run
  "$bin" db diff "$ref" "$1" >"$tmp/diff.txt" 2>&1 || { cat "$tmp/diff.txt" >&2; return 1; }
}

# ---- 1. reference: a local unsharded run -----------------------------------------------------------
ref=$tmp/reference.db
log "local unsharded reference run of $scenario"
interruptible "$bin" generate --scenario "$scenario" --db "$ref" --jobs "$cpus" --quiet >"$tmp/reference.txt" 2>&1 ||
  { cat "$tmp/reference.txt" >&2; fail "reference generate failed"; }
"$bin" db coverage "$ref" >/dev/null || fail "reference run is incomplete"

# ---- 2. a clean sharded submission ---------------------------------------------------------------
out1=$tmp/out1
"$slurm_dir/submit.sh" --scenario "$scenario" --out "$out1" --shards 2 --cpus-per-task 1 --merge-cpus "$cpus" \
  --binary "$bin" --dry-run >"$tmp/dry.txt" || fail "submit.sh --dry-run failed"
grep -q -- '--array=0-1' "$tmp/dry.txt" && grep -q -- '--dependency=afterany' "$tmp/dry.txt" ||
  { cat "$tmp/dry.txt"; fail "--dry-run does not print the array and the dependent merge job"; }
[[ ! -e "$out1" ]] || fail "--dry-run created $out1"
read -r array1 merge1 < <("$slurm_dir/submit.sh" --scenario "$scenario" --out "$out1" --shards 2 \
  --cpus-per-task 1 --merge-cpus "$cpus" --binary "$bin") || fail "submit.sh failed"
[[ -n "${merge1:-}" ]] || fail "submit.sh printed no job ids"
log "submission 1: array $array1, merge $merge1"
[[ -f "$out1/submission.env" && -f "$out1/jobs.tsv" ]] || fail "submission not recorded in $out1"
s=$(wait_job "$merge1" 900) || fail "merge job $merge1 did not finish: $s"
log "merge job $merge1: $s, exit $(job_exit "$merge1"), status $(cat "$out1/merge.status" 2>/dev/null)"
[[ "$s" == COMPLETED ]] || fail "merge job $merge1 ended $s"
[[ "$(cat "$out1/merge.status")" == ok ]] || fail "merge.status: $(cat "$out1/merge.status")"
"$bin" db validate "$out1/merged.db" >/dev/null || fail "merged.db does not validate"
"$bin" db coverage "$out1/merged.db" >/dev/null || fail "merged.db is incomplete"
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if d["complete"] else 1)' "$out1/coverage.json" ||
  fail "coverage.json does not say complete"
same_as_reference "$out1/merged.db" || fail "merged.db differs from the unsharded reference"
log "submission 1: merged.db valid, complete, equal to the unsharded run"
out=$("$slurm_dir/resubmit.sh" "$out1") || fail "resubmit.sh on a complete run failed"
[[ "$out" == "nothing to resubmit"* ]] || fail "resubmit.sh on a complete run: $out"

# ---- 3. a submission with one shard cancelled midway, then resubmit ---------------------------------
out2=$tmp/out2
read -r array2 merge2 < <("$slurm_dir/submit.sh" --scenario "$scenario" --out "$out2" --shards 2 \
  --cpus-per-task 1 --merge-cpus "$cpus" --binary "$bin") || fail "second submit.sh failed"
log "submission 2: array $array2, merge $merge2; waiting for shard 1's first node"
start=$SECONDS
until [[ -f "$out2/shard-1.db" ]] && d=$("$bin" db info --list done "$out2/shard-1.db" 2>/dev/null) && [[ -n "$d" ]]; do
  ((SECONDS - start < 600)) || fail "shard 1 stored no node within 600 s"
  [[ "$(job_state "${array2}_1")" =~ ^(PENDING|RUNNING|CONFIGURING)$ ]] || fail "shard task ${array2}_1 is $(job_state "${array2}_1") before storing a node"
  sleep 1
done
scancel "${array2}_1" || fail "scancel ${array2}_1 failed"
log "cancelled ${array2}_1 after it stored node(s) $d"
s=$(wait_job "$merge2" 900) || fail "merge job $merge2 did not finish: $s"
st=$(cat "$out2/merge.status" 2>/dev/null)
log "merge job $merge2: $s, exit $(job_exit "$merge2"), status '$st'"
[[ "$s" == FAILED && "$(job_exit "$merge2")" == 2:0 ]] || fail "merge job after the cancel ended $s, exit $(job_exit "$merge2") (want FAILED, 2:0)"
[[ "$st" == missing* ]] || fail "merge.status after the cancel: '$st'"
grep -q "in-range nodes missing" "$out2"/logs/merge."$merge2".out || fail "merge log does not print the missing ranges"

"$slurm_dir/resubmit.sh" "$out2" --dry-run >"$tmp/redry.txt" 2>&1 || { cat "$tmp/redry.txt"; fail "resubmit.sh --dry-run failed"; }
grep -q -- '--array=1 ' "$tmp/redry.txt" || { cat "$tmp/redry.txt"; fail "resubmit.sh --dry-run does not resubmit shard 1 only"; }
read -r array3 merge3 < <("$slurm_dir/resubmit.sh" "$out2") || fail "resubmit.sh failed"
[[ -n "${merge3:-}" ]] || fail "resubmit.sh printed no job ids"
[[ "$(tail -n 1 "$out2/jobs.tsv" | cut -f2,4)" == $'resubmit\t1' ]] || fail "jobs.tsv: $(tail -n 1 "$out2/jobs.tsv")"
log "resubmitted shard 1: array $array3, merge $merge3"
s=$(wait_job "$merge3" 900) || fail "merge job $merge3 did not finish: $s"
log "merge job $merge3: $s, status $(cat "$out2/merge.status" 2>/dev/null)"
[[ "$s" == COMPLETED && "$(cat "$out2/merge.status")" == ok ]] || fail "merge after resubmit ended $s"
"$bin" db validate "$out2/merged.db" >/dev/null || fail "resubmitted merged.db does not validate"
"$bin" db coverage "$out2/merged.db" >/dev/null || fail "resubmitted merged.db is incomplete"
same_as_reference "$out2/merged.db" || fail "resubmitted merged.db differs from the unsharded reference"

# ---- 4. nightly.sh --slurm: regenerates through submit.sh, publishes, then a rerun changes nothing ---
nightly=("$src/scripts/nightly.sh" --scenario "$scenario" --published "$tmp/pub/grid.db" --workdir "$tmp/nightly"
         --slurm --shards 2 --cpus-per-task 1 --merge-cpus "$cpus" --poll 2 --date slurmday --binary "$bin")
log "nightly.sh --slurm: first publication"
interruptible "${nightly[@]}" >"$tmp/nightly.txt" 2>&1 || { cat "$tmp/nightly.txt" >&2; fail "nightly.sh --slurm exited $?"; }
[[ -f "$tmp/pub/grid.db" ]] || { cat "$tmp/nightly.txt" >&2; fail "nightly.sh --slurm did not publish"; }
same_as_reference "$tmp/pub/grid.db" || fail "the database nightly.sh --slurm published differs from the unsharded reference"
interruptible "${nightly[@]}" >"$tmp/nightly.txt" 2>&1 || { cat "$tmp/nightly.txt" >&2; fail "the rerun of nightly.sh --slurm exited $?"; }
grep -q "no change" "$tmp/nightly.txt" || { cat "$tmp/nightly.txt" >&2; fail "the rerun of nightly.sh --slurm did not report 'no change'"; }
[[ $(wc -l <"$tmp/nightly/slurmday.slurm/jobs.tsv") == 1 ]] || fail "the rerun of nightly.sh --slurm submitted again"
log "nightly.sh --slurm published a database equal to the unsharded run; its rerun changed nothing"
log "PASS (submission, merge, cancel, resubmit, nightly --slurm) in $((SECONDS - t0)) s"
