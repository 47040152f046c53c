#!/usr/bin/env bash
# ctest -L cluster: tools/slurm on a real Slurm, a throwaway one-node cluster on localhost.
# Usage: tests/cluster/test_slurm.sh TRANSFORMABLE SOURCE_DIR
#
# Starts munged, slurmctld and slurmd (Debian's munge and slurm-wlm; nothing read from
# /etc/slurm or /etc/munge: a fresh key, slurm.conf, state, spool, logs and pid files, all in
# one mktemp -d folder, and ports of their own), submits a 5-job manifest (one job made to
# fail, one not collision-free) with tools/slurm/submit.sh as 4 array tasks and a summary job, waits for them, runs the
# same manifest locally with `transformable batch`, and checks each task's state, that every
# job's report.json is the same on both but for the clocks, the command line and the thread cap
# (and every other file byte for byte), and that summary.md lists every job that did not fail.
# The daemons are stopped by their process ids and the folder removed on any exit. Needs root
# (the daemons run as root here); exits 77 (skipped) without root or the packages. About 35 s.
set -euo pipefail
export PATH=/usr/sbin:/sbin:$PATH
[ $# -eq 2 ] || { echo "usage: $0 TRANSFORMABLE SOURCE_DIR" >&2; exit 2; }
bin=$(realpath "$1")
src=$(realpath "$2")
started=$SECONDS

skip() {
  echo "SKIP: $*"
  exit 77
}
[ "$(id -u)" -eq 0 ] || skip "the throwaway cluster's daemons run as root; run as root"
for c in munged mungekey slurmctld slurmd sbatch squeue sinfo scontrol scancel jq; do
  command -v "$c" >/dev/null || skip "$c not found (tools/deps.sh installs slurm-wlm, munge and jq)"
done
# Nothing from a surrounding Slurm job (or the user's defaults) may reach this cluster's jobs.
while read -r v; do
  case $v in SLURM_* | SBATCH_* | SALLOC_* | SRUN_*) unset "$v" ;; esac
done < <(compgen -e)

T=$(mktemp -d "${TMPDIR:-/tmp}/transformable-slurm.XXXXXX")
chmod 755 "$T"  # munged wants its socket's folders searchable by all and writable only by root
mkdir -m 700 "$T/munge"
mkdir -m 755 "$T/sock" "$T/state" "$T/spool" "$T/log"
# Every daemon (and so every job step they start) carries this variable: how the test finds
# what it started, and nothing else.
marker="TRANSFORMABLE_SLURM_TEST=$T"
pids=()
stopped=0

say() { echo "test_slurm: $*"; }
fail() {
  echo "test_slurm: FAIL: $*" >&2
  exit 1
}
# The processes started by this test: those whose environment holds the marker.
ours() {
  { grep -lzxF "$marker" /proc/[0-9]*/environ 2>/dev/null || true; } | sed 's|^/proc/\([0-9]*\)/environ$|\1|'
}
alive() {
  local p
  for p in "$@"; do kill -0 "$p" 2>/dev/null && return 0; done
  return 1
}
# Sends SIGTERM to the processes "$@", and SIGKILL to those still there after $grace seconds.
terminate() {
  [ $# -gt 0 ] || return 0
  kill -TERM "$@" 2>/dev/null || true
  local until=$((SECONDS + grace))
  while alive "$@" && [ "$SECONDS" -lt "$until" ]; do sleep 0.2; done
  kill -KILL "$@" 2>/dev/null || true
}
# Cancels the jobs, stops slurmd, slurmctld and munged by their pids (from their pid files and
# as started), then whatever else still carries the marker (a job step outlives slurmd).
stop_cluster() {
  [ "$stopped" -eq 0 ] || return 0
  stopped=1
  local grace=10 d p
  if [ -n "${array:-}" ] && alive "${ctld_pid:-}"; then
    scancel "$array" ${summary:-} 2>/dev/null || true
    wait_for 20 done_all || true
  fi
  for d in slurmd:2 slurmctld:1 munged:0; do
    p=$(cat "$T/log/${d%:*}.pid" 2>/dev/null || true)
    terminate $p ${pids[${d#*:}]:-}
  done
  grace=5
  terminate $(ours)
  wait 2>/dev/null || true
}
show_logs() {
  local f
  echo "---- jobs" >&2
  scontrol -o show job >&2 2>/dev/null || true
  for f in "$T"/log/*.log "$T"/log/*.out "$T"/cluster/slurm-logs/*.out; do
    [ -f "$f" ] || continue
    echo "---- $f" >&2
    tail -n 60 "$f" >&2
  done
}
on_exit() {
  local rc=$?
  trap - EXIT
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 77 ]; then show_logs; fi
  stop_cluster
  rm -rf "$T"
  exit "$rc"
}
trap on_exit EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
# Waits until "$@" succeeds, for at most $1 seconds ($2...: the command).
wait_for() {
  local limit=$1
  shift
  local until=$((SECONDS + limit))
  until "$@"; do
    [ "$SECONDS" -lt "$until" ] || return 1
    sleep 0.5
  done
}

# No job of the test left queued or running.
done_all() { [ -z "$(squeue -h -j "$array${summary:+,$summary}" -o %i 2>/dev/null)" ]; }

# Two free ports, not Slurm's defaults (6817, 6818), so that a real cluster is never reached.
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
port=26817
until port_free "$port" && port_free $((port + 1)); do
  port=$((port + 2))
  [ "$port" -lt 26917 ] || fail "no free port pair from 26817 to 26917"
done
say "cluster in $T, slurmctld on port $port, slurmd on $((port + 1))"

# munge: a fresh key, its own socket; slurm.conf names the socket (AuthInfo), for the daemons'
# and the clients' libslurm alike.
mungekey --create --keyfile="$T/munge/munge.key"
chmod 600 "$T/munge/munge.key"
env "$marker" munged --foreground --socket="$T/sock/munge.socket" --key-file="$T/munge/munge.key" \
  --pid-file="$T/log/munged.pid" --log-file="$T/log/munged.log" --seed-file="$T/munge/munged.seed" \
  </dev/null >>"$T/log/munged.out" 2>&1 &
pids+=($!)
wait_for 20 test -S "$T/sock/munge.socket" || fail "munged did not start"

cpus=$(nproc)
cat >"$T/slurm.conf" <<EOF
# A throwaway one-node cluster for tests/cluster/test_slurm.sh.
ClusterName=transformable-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/sock/munge.socket
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/log/slurmctld.pid
SlurmdPidFile=$T/log/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=3600
KillWait=5
MailProg=/bin/true
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=500 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf  # for sbatch, squeue, sinfo, scontrol, scancel
env "$marker" slurmctld -D -c -f "$T/slurm.conf" </dev/null >>"$T/log/slurmctld.out" 2>&1 &
ctld_pid=$!
pids+=($ctld_pid)
wait_for 30 scontrol ping >/dev/null 2>&1 || fail "slurmctld did not answer"
env "$marker" slurmd -D -N localhost -f "$T/slurm.conf" </dev/null >>"$T/log/slurmd.out" 2>&1 &
pids+=($!)
node_idle() { [ "$(sinfo -h -N -n localhost -o %T 2>/dev/null)" = idle ]; }
wait_for 60 node_idle || fail "the node did not become idle: $(sinfo -N 2>&1)"
# Each daemon's pid file names the process started here (how stop_cluster finds them too).
for d in munged:0 slurmctld:1 slurmd:2; do
  f=$T/log/${d%:*}.pid
  [ "$(cat "$f" 2>/dev/null)" = "${pids[${d#*:}]}" ] || fail "$f does not hold ${d%:*}'s pid ${pids[${d#*:}]}"
done
say "cluster up after $((SECONDS - started)) s (pids ${pids[*]})"

# The manifest beside copies of two of the repo's scenes (its paths are relative to it): three
# chair jobs (tasks 1 to 3), and in shard 0 a car job and one that fails at once (over its
# memory budget, no report.json), so that task 0 fails and the summary must still run
# (afterany) and list the four that wrote their reports. The four runs are collision-free at
# resolution 48 (measured: the car's since its parts are confined to their bones' regions).
mkdir -p "$T/work/scenes"
cp -r "$src/scenes/car-robot" "$src/scenes/board-chair" "$T/work/scenes/"
cat >"$T/work/manifest.json" <<'EOF'
{"jobs": [
  {"scene": "scenes/car-robot/scene.json", "out": "car-s1", "options": {"seed": 1, "resolution": 48}},
  {"scene": "scenes/board-chair/scene.json", "out": "chair-s1", "options": {"seed": 1, "resolution": 48}},
  {"scene": "scenes/board-chair/scene.json", "out": "chair-s2", "options": {"seed": 2, "resolution": 48}},
  {"scene": "scenes/board-chair/scene.json", "out": "chair-s3", "options": {"seed": 3, "resolution": 48}},
  {"scene": "scenes/board-chair/scene.json", "out": "over-budget", "options": {"resolution": 48, "max_memory": "1K"}}
]}
EOF
names=(car-s1 chair-s1 chair-s2 chair-s3)

ids=$(env "$marker" TRANSFORMABLE="$bin" "$src/tools/slurm/submit.sh" "$T/work/manifest.json" 4 "$T/cluster" --cpus-per-task=1)
read -r array summary <<<"$ids"
[[ $array =~ ^[0-9]+$ && $summary =~ ^[0-9]+$ ]] || fail "submit.sh printed '$ids', expected two job ids"
say "submitted the array $array and the summary $summary"
limit=$((420 - (SECONDS - started)))
wait_for "$limit" done_all || fail "the jobs were not done after $limit s"
say "cluster jobs done after $((SECONDS - started)) s"
alive "$ctld_pid" || fail "slurmctld died"

# Array tasks 1 to 3 completed with exit status 0, task 0 failed with 1 (its over-budget job),
# and the summary job ran anyway and completed.
tasks=$(scontrol -o show job "$array")
[ "$(grep -c 'ArrayTaskId=' <<<"$tasks")" -eq 4 ] || fail "expected 4 array tasks: $tasks"
for i in 0 1 2 3; do
  line=$(grep " ArrayTaskId=$i " <<<"$tasks" || true)
  want='JobState=COMPLETED .*ExitCode=0:0'
  [ "$i" -ne 0 ] || want='JobState=FAILED .*ExitCode=1:0'
  grep -q "$want" <<<"$line" || fail "array task $i: expected $want: $line"
done
grep -q 'over the memory budget' "$T/cluster/slurm-logs/batch-${array}_0.out" ||
  fail "task 0's log does not say why its job failed"
scontrol -o show job "$summary" | grep -q 'JobState=COMPLETED .*ExitCode=0:0' ||
  fail "the summary job did not complete: $(scontrol -o show job "$summary")"

# The same manifest locally (exit 1: the over-budget job); a SLURM_CPUS_PER_TASK that is not a
# number is ignored.
status=0
SLURM_CPUS_PER_TASK=two "$bin" batch "$T/work/manifest.json" --out "$T/local" --quiet 2>"$T/local.err" || status=$?
[ "$status" -eq 1 ] || { cat "$T/local.err" >&2; fail "transformable batch (local) exited $status, expected 1"; }
[ ! -e "$T/cluster/over-budget" ] && [ ! -e "$T/local/over-budget" ] || fail "the over-budget job left a folder"
say "local batch done after $((SECONDS - started)) s"

# report.json alike but for what differs between two local runs of the same manifest, or with
# where and how it ran: the clocks (timings; segmentation.seconds and seconds_per_iteration,
# refinement.seconds, planning.seconds, level1_seconds and level2_seconds, each planning
# segment's seconds, inputs.*.fidelity.seconds; not the paper's constant paper_*_seconds*),
# transformable.command (batch's own argv: --out, --shard) and options.threads (the thread cap:
# SLURM_CPUS_PER_TASK on the cluster, none locally; results do not depend on it). No hostname
# or date is written. Every other file is byte for byte the same, but parts.vdb, whose header
# holds a UUID drawn per file (bytes 22 to 57).
strip='del(.timings, .transformable.command, .options.threads)
  | walk(if type == "object"
         then with_entries(select(.key | test("^(seconds|seconds_per_iteration|level[12]_seconds)$") | not))
         else . end)'
for n in "${names[@]}"; do
  c=$T/cluster/$n l=$T/local/$n
  [ -f "$c/report.json" ] || fail "$n: no report.json from the cluster"
  [ -f "$l/report.json" ] || fail "$n: no report.json from the local run"
  [ "$(jq '.options.threads' "$c/report.json")" = 1 ] ||
    fail "$n: the cluster's options.threads is $(jq '.options.threads' "$c/report.json"), not SLURM_CPUS_PER_TASK=1"
  [ "$(jq '.options.threads' "$l/report.json")" = 0 ] || fail "$n: SLURM_CPUS_PER_TASK=two was not ignored"
  [ "$(jq '.check.collision_free' "$c/report.json")" = true ] || fail "$n: collision_free is not true"
  if ! diff <(jq -S "$strip" "$c/report.json") <(jq -S "$strip" "$l/report.json") >"$T/diff.txt"; then
    head -n 40 "$T/diff.txt" >&2
    fail "$n: report.json differs between the cluster and the local run"
  fi
  files=$(cd "$c" && find . -type f | sort)
  [ "$files" = "$(cd "$l" && find . -type f | sort)" ] || fail "$n: not the same files on the cluster and locally"
  while read -r f; do
    case $f in
      ./report.json) ;;
      ./parts.vdb)
        [ "$(stat -c %s "$c/$f")" = "$(stat -c %s "$l/$f")" ] &&
          { cmp -l "$c/$f" "$l/$f" || true; } | awk '$1 < 22 || $1 > 57 { bad = 1 } END { exit bad }' ||
          fail "$n: parts.vdb differs beyond its UUID" ;;
      *) cmp -s "$c/$f" "$l/$f" || fail "$n: $f differs between the cluster and the local run" ;;
    esac
  done <<<"$files"
done

# summary.md: a Markdown table with one row per job that wrote its report.
md=$T/cluster/summary.md
[ -f "$md" ] || fail "no summary.md"
[ "$(head -c 6 "$md")" = "| run " ] || fail "summary.md does not start with the table's header: $(head -n 1 "$md")"
rows=$(tail -n +3 "$md")
[ "$(grep -c '^| ' <<<"$rows")" -eq ${#names[@]} ] || fail "summary.md should have ${#names[@]} rows: $rows"
for n in "${names[@]}"; do
  grep -q "^| $n | " <<<"$rows" || fail "summary.md has no row for $n"
done
say "reports alike, summary complete after $((SECONDS - started)) s"

# Stopped, and nothing of it left running.
stop_cluster
left=$(ours)
[ -z "$left" ] || fail "processes of the test cluster still running: $(ps -o pid=,args= -p "$(tr '\n' , <<<"$left" | sed 's/,$//')")"
! alive "${pids[@]}" || fail "a daemon is still running"
say "passed in $((SECONDS - started)) s"
