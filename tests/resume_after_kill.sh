#!/usr/bin/env bash
# render --resume after kill -9 (issue: resumable runs). Usage:
#   resume_after_kill.sh CINESCHED WORKDIR MPIEXEC [MPIEXEC FLAGS...]
# - a run killed mid-way leaves its staging directory; --resume keeps its
#   images and renders only the others, and the database it seals holds the
#   same files, byte for byte, as an uninterrupted run (run.json aside);
# - that holds across rank counts and policies (killed at 2 ranks under
#   no-gather, resumed at 1 under traditional);
# - a kept image that does not read back whole is rendered again;
# - a staging directory of another job is not resumed, and is removed;
# - a database already complete for the job is kept as it is;
# - --policy all's database, killed with one policy's database sealed and the next one's
#   half staged, resumes both at 2 ranks and seals what an uninterrupted run seals;
# - a mesh file edited in place, keeping its size and modification time, is another job.
set -u
exe="$1"
work="$2"
shift 2
mpiexec=("$@")
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
job=(--cells 16 --images 40 --resolution 256x256 --camera cinema --threads 1)
run() { "$exe" --log-level info render "${job[@]}" "$@"; }

# Every file of database $1 but run.json against database $2's, byte for byte.
same_database() {
  local a="$1" b="$2" f
  [ "$(ls -A "$a" | sort)" = "$(ls -A "$b" | sort)" ] || { echo "files differ"; return 1; }
  for f in $(ls -A "$a"); do
    [ "$f" = run.json ] && continue
    cmp -s "$a/$f" "$b/$f" || { echo "$f differs"; return 1; }
  done
}
images_in() { ls "$1" 2>/dev/null | grep -c '^image_'; }

# SIGKILL to a process and every descendant (mpiexec's ranks are not in
# its process group), children first stopped so none outlives the kill.
kill_tree() {
  local child
  kill -STOP "$1" 2>/dev/null
  for child in $(pgrep -P "$1"); do kill_tree "$child"; done
  kill -9 "$1" 2>/dev/null
}

# A process and every descendant, by pid.
tree() {
  local child
  echo "$1"
  for child in $(pgrep -P "$1"); do tree "$child"; done
}

# Starts a run in the background, kills it and every rank with SIGKILL once
# its staging directory holds at least $1 images, and prints how many it
# held. $2...: the command. The run goes on in slices of 5 ms and is counted
# while every process of it is stopped (one builtin kill for all, no fork in
# between), so a burst of writes (no-gather writes its 40 images within
# 20 ms) cannot carry it past the count to the end unseen, however loaded
# the machine.
kill_after_images() {
  local want="$1" n=0 staging pids
  shift
  "$@" >killed.txt 2>&1 &
  local pid=$!
  pids=$pid
  for _ in $(seq 20000); do
    kill -STOP $pids 2>/dev/null
    pids=$(tree $pid)
    kill -STOP $pids 2>/dev/null # any process forked since the last slice
    staging=$(ls -d $staged 2>/dev/null | head -1)
    n=$(images_in "$staging")
    [ "$n" -ge "$want" ] && break
    kill -0 $pid 2>/dev/null || break
    kill -CONT $pids 2>/dev/null
    sleep 0.005
  done
  kill_tree $pid
  wait $pid 2>/dev/null
  images_in "$(ls -d $staged 2>/dev/null | head -1)"
}
staged='db.cdb.partial-*' # where kill_after_images counts the images staged

run --policy traditional --out ref.cdb >ref.txt 2>&1 || fail "reference run: $(cat ref.txt)"
[ "$(images_in ref.cdb)" = 40 ] || fail "reference run: $(images_in ref.cdb) images"

echo "== killed at 2 ranks, resumed at 1 rank under another policy"
# Killed under traditional, which writes its images one by one as they are
# composited: a batch policy writes its 40 small images in one burst that
# can end within one 5 ms slice, leaving nothing mid-run to kill.
kept=$(kill_after_images 8 "${mpiexec[@]}" 2 "$exe" render "${job[@]}" --policy traditional \
  --out db.cdb)
[ -e db.cdb ] && fail "a killed first run left db.cdb"
[ "$kept" -ge 1 ] && [ "$kept" -lt 40 ] || fail "the kill was not mid-run: $kept images staged"
run --policy no-gather --out db.cdb --resume >resume.txt 2>&1 || fail "resume: $(cat resume.txt)"
grep -q "$kept of 40 images kept, $((40 - kept)) to render" resume.txt ||
  fail "resume: expected $kept kept: $(cat resume.txt)"
why=$(same_database ref.cdb db.cdb) || fail "resumed database differs: $why"
grep -q "\"images_kept\": $kept" db.cdb/run.json || fail "run.json: no images_kept $kept"
[ -z "$(ls -d db.cdb.partial-* 2>/dev/null)" ] || fail "staging left after the resume"

echo "== a kept image that does not read back whole"
rm -rf db.cdb
kept=$(kill_after_images 6 "$exe" render "${job[@]}" --policy traditional --out db.cdb)
staging=$(ls -d db.cdb.partial-* | head -1)
[ "$kept" -ge 2 ] || fail "too few images staged: $kept"
truncate -s 100 "$staging/image_0001.png"
run --policy traditional --out db.cdb --resume >resume.txt 2>&1 || fail "resume: $(cat resume.txt)"
grep -q "$((kept - 1)) of 40 images kept.*1 that did not read back whole removed" resume.txt ||
  fail "truncated image: $(cat resume.txt)"
why=$(same_database ref.cdb db.cdb) || fail "resumed database differs: $why"

echo "== a database already complete for the job"
inode=$(stat -c %i db.cdb/image_0000.png)
run --policy no-gather --out db.cdb --resume >resume.txt 2>&1 || fail "resume: $(cat resume.txt)"
grep -q "already holds this job's 40 images" resume.txt || fail "complete: $(cat resume.txt)"
[ "$(stat -c %i db.cdb/image_0000.png)" = "$inode" ] || fail "a complete database was rewritten"

echo "== a complete database whose run.json rank 0 alone cannot read, at 2 ranks"
# Rank 0 fails alone where it looks for the run to resume: every rank must
# end with that rank's failure (exit 3), none wait for it.
cp -a db.cdb unreadable.cdb && echo '{"cut' >unreadable.cdb/run.json
rc=0
# stderr alone: mpiexec forwards a rank's stdout (the log) and stderr through
# separate pipes, so in one file a log line can land inside the message.
timeout 60 "${mpiexec[@]}" 2 "$exe" render "${job[@]}" --policy no-gather --out unreadable.cdb \
  --resume >resume.log 2>resume.txt || rc=$?
[ "$rc" -eq 3 ] || fail "unreadable run.json: exit $rc, expected 3: $(cat resume.txt)"
grep -q "the run failed: rank 0, task 'looking for a run to resume'" resume.txt ||
  fail "unreadable run.json: $(cat resume.txt)"
[ "$(cat unreadable.cdb/run.json)" = '{"cut' ] || fail "unreadable run.json was replaced"

echo "== --policy all: killed mid-way, resumed at 2 ranks"
run --policy all --out ref-set >ref.txt 2>&1 || fail "reference set: $(cat ref.txt)"
staged='set.partial-*/render-then-composite.cdb.partial-*'
kept=$(kill_after_images 4 "$exe" render "${job[@]}" --policy all --out set)
staged='db.cdb.partial-*'
[ -e set ] && fail "a killed --policy all left set"
ls -d set.partial-*/traditional.cdb >/dev/null 2>&1 || fail "the kill was not after traditional's seal"
"${mpiexec[@]}" 2 "$exe" --log-level info render "${job[@]}" --policy all --out set --resume \
  >resume.txt 2>&1 || fail "resume --policy all at 2 ranks: $(cat resume.txt)"
grep -q "traditional.cdb  (kept)" resume.txt || fail "traditional.cdb not kept: $(cat resume.txt)"
grep -q "$kept of 40 images kept" resume.txt || fail "render-then-composite: expected $kept kept: $(cat resume.txt)"
for db in ref-set/*.cdb; do
  why=$(same_database "$db" "set/$(basename "$db")") || fail "resumed $(basename "$db") differs: $why"
done
[ -z "$(ls -d set.partial-* set.lock 2>/dev/null)" ] || fail "left after the resumed set"
inode=$(stat -c %i set/pipelined.cdb/image_0000.png)
"${mpiexec[@]}" 2 "$exe" --log-level info render "${job[@]}" --policy all --out set --resume \
  >resume.txt 2>&1 || fail "resume of a complete set: $(cat resume.txt)"
grep -q "already holds this job's databases" resume.txt || fail "complete set: $(cat resume.txt)"
[ "$(grep -c '(kept)' resume.txt)" = 7 ] || fail "complete set: $(cat resume.txt)"
[ "$(stat -c %i set/pipelined.cdb/image_0000.png)" = "$inode" ] || fail "a complete set was rewritten"

echo "== a mesh file edited in place, its size and modification time kept"
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 0 2 3\n3 1 2 3\n' >tetra.ply
cp -p tetra.ply tetra.stamp
rm -rf db.cdb
kept=$(kill_after_images 4 "$exe" render "${job[@]}" --workload mesh:tetra.ply --policy traditional --out db.cdb)
[ "$kept" -ge 1 ] || fail "mesh: nothing staged before the kill"
sed -i 's/^0 0 1$/0 0 2/' tetra.ply
touch -r tetra.stamp tetra.ply
[ "$(stat -c %s.%Y tetra.ply)" = "$(stat -c %s.%Y tetra.stamp)" ] || fail "mesh: size or time changed"
cmp -s tetra.ply tetra.stamp && fail "mesh: the edit did not change the file"
run --workload mesh:tetra.ply --policy traditional --out db.cdb --resume >resume.txt 2>&1 ||
  fail "mesh resume: $(cat resume.txt)"
grep -q "nothing to resume" resume.txt || fail "an edited mesh was resumed: $(cat resume.txt)"
grep -q "images_kept" db.cdb/run.json && fail "an edited mesh's images were kept"

echo "== a staging directory of another job"
rm -rf db.cdb
kept=$(kill_after_images 4 "$exe" render "${job[@]}" --policy traditional --out db.cdb)
job=(--cells 16 --images 40 --resolution 256x192 --camera cinema --threads 1)
run --policy traditional --out db.cdb --resume >resume.txt 2>&1 || fail "resume: $(cat resume.txt)"
grep -q "nothing to resume" resume.txt || fail "another job was resumed: $(cat resume.txt)"
grep -q "images_kept" db.cdb/run.json && fail "another job's images were kept"
[ -z "$(ls -d db.cdb.partial-* 2>/dev/null)" ] || fail "the other job's staging was left"

echo "== --resume with --repeat"
run --policy traditional --out db.cdb --resume --repeat 2 >resume.txt 2>&1
rc=$?
[ $rc -eq 2 ] || fail "--resume --repeat: exit $rc, expected 2"
grep -q -- "--resume: cannot be combined with --repeat" resume.txt || fail "message: $(cat resume.txt)"

[ $failures -eq 0 ] && echo "all resume checks passed"
exit $((failures > 0))
