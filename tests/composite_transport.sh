#!/usr/bin/env bash
# `render --composite-transport`: on one node the in-place path (auto, shared)
# writes the same database as the message path, file for file, for C(i),
# the no-gather batch and MC then gather, static and explorable; it sends no
# byte (run.json's per-rank bytes_sent), the message path does, and each
# records what its calls took (composite_transport_used). Under a
# memory budget auto takes the message path, and shared is refused with exit
# code 2, naming the flag's value, leaving no database; so is shared where
# the node's shared-memory directory has no room for the arena. Usage:
#   composite_transport.sh CINESCHED WORKDIR NP MPIEXEC [MPIEXEC FLAGS...]
set -u
exe="$1"
work="$2"
np="$3"
shift 3
mpiexec=("$@")
py=/usr/bin/python3 # Debian's (a pyenv python3 may shadow it)
rm -rf "$work" && mkdir -p "$work" || exit 1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

render() { # OUT TRANSPORT ARGS...
  local out=$1 transport=$2
  shift 2
  "${mpiexec[@]}" -n "$np" "$exe" --log-level warn render --workload imbalanced --images 5 \
    --resolution 96x64 --compositor radix-k --composite-transport "$transport" --out "$out" "$@"
}

# RUN_JSON: what its composites took (composite_transport_used) and how
# many calls took each path: "USED IN_PLACE AS_MESSAGES" (composites and
# gathers together), checked against each other.
used() {
  "$py" -c '
import json, sys
r = json.load(open(sys.argv[1]))
c = r["composite_transport_calls"]
i, m = c["composites_in_place"] + c["gathers_in_place"], c["composites_as_messages"] + c["gathers_as_messages"]
print(r["composite_transport_used"], i, m)' "$1"
}
# RUN_JSON WANT: the run recorded WANT (shared or messages) for every call.
check_used() {
  local got
  got=$(used "$1")
  case $2 in
    shared) [[ $got =~ ^shared\ [1-9][0-9]*\ 0$ ]] ;;
    messages) [[ $got =~ ^messages\ 0\ [1-9][0-9]*$ ]] ;;
  esac || fail "$1: composite_transport_used and calls '$got', expected every call $2"
}

sent() { # RUN_JSON: the bytes every rank sent, summed
  "$py" -c 'import json, sys; print(sum(r["bytes_sent"] for r in json.load(open(sys.argv[1]))["per_rank"]))' "$1"
}

for type in static explorable; do
  for policy in traditional no-gather multi-composite; do
    case=$type-$policy
    render "$work/$case-messages" messages --type "$type" --policy "$policy" >"$work/$case-messages.log" 2>&1 ||
      fail "$case: messages exited $?"
    for transport in auto shared; do
      d=$work/$case-$transport
      render "$d" "$transport" --type "$type" --policy "$policy" >"$d.log" 2>&1 || fail "$case: $transport exited $?"
      (cd "$work/$case-messages" && find . -type f ! -name run.json | sort) >"$d.files"
      [[ -s $d.files ]] || fail "$case: the message path wrote no files"
      while read -r f; do
        # PNGs byte for byte; EXR headers hold a time, so their pixels exactly.
        if [[ $f == *.exr ]]; then
          idiff -q -fail 0 -failpercent 0 -warn 0 "$work/$case-messages/$f" "$d/$f" >/dev/null 2>&1
        else
          cmp -s "$work/$case-messages/$f" "$d/$f"
        fi || fail "$case: $transport's $f differs from the message path's"
      done <"$d.files"
      [[ $(sent "$d/run.json") == 0 ]] || fail "$case: $transport sent $(sent "$d/run.json") bytes on one node"
      check_used "$d/run.json" shared
      # The transport asked for stays as asked.
      "$py" -c 'import json, sys; sys.exit(json.load(open(sys.argv[1]))["composite_transport"] != sys.argv[2])' \
        "$d/run.json" "$transport" || fail "$case: composite_transport is not '$transport'"
    done
    check_used "$work/$case-messages/run.json" messages
    if ((np > 1)); then
      [[ $(sent "$work/$case-messages/run.json") -gt 0 ]] || fail "$case: the forced message path sent nothing"
    fi
  done
done

# Under a budget: auto sends messages, shared is refused.
render "$work/budget-auto" auto --budget 64MiB >"$work/budget-auto.log" 2>&1 || fail "budget auto exited $?"
check_used "$work/budget-auto/run.json" messages
if ((np > 1)); then
  [[ $(sent "$work/budget-auto/run.json") -gt 0 ]] || fail "budget auto sent nothing: not the message path"
fi
render "$work/budget-shared" shared --budget 64MiB >"$work/budget-shared.log" 2>&1
rc=$?
[[ $rc == 2 ]] || fail "budget shared exited $rc, expected 2"
grep -q "transport 'shared' needs an unlimited memory budget" "$work/budget-shared.log" ||
  fail "budget shared: no message naming the transport"
[[ ! -e $work/budget-shared ]] || fail "budget shared left a database behind"

# No room for the arena where Open MPI backs shared windows (a directory
# that does not exist has none): auto sends messages and writes the same
# files, shared is refused naming the directory, both before Open MPI is
# asked for a window it could not make.
export OMPI_MCA_osc_sm_backing_directory=$work/no-such-directory
render "$work/room-auto" auto --type static --policy traditional >"$work/room-auto.log" 2>&1 || fail "no room, auto exited $?"
check_used "$work/room-auto/run.json" messages
pngs=$(cd "$work/static-traditional-messages" && find . -type f -name '*.png' | sort)
[[ -n $pngs ]] || fail "no room: the message path wrote no PNG to compare"
for f in $pngs; do
  cmp -s "$work/static-traditional-messages/$f" "$work/room-auto/$f" || fail "no room, auto: $f differs"
done
if ((np > 1)); then
  [[ $(sent "$work/room-auto/run.json") -gt 0 ]] || fail "no room, auto sent nothing: not the message path"
fi
render "$work/room-shared" shared >"$work/room-shared.log" 2>&1
rc=$?
[[ $rc == 2 ]] || fail "no room, shared exited $rc, expected 2"
grep -q "no-such-directory has no room for the arena" "$work/room-shared.log" ||
  fail "no room, shared: no message naming the directory"
[[ ! -e $work/room-shared ]] || fail "no room, shared left a database behind"
unset OMPI_MCA_osc_sm_backing_directory

# A bad value is a usage error naming the allowed ones.
"$exe" render --composite-transport pipes --out "$work/bad" >"$work/bad.log" 2>&1
rc=$?
[[ $rc == 2 ]] || fail "--composite-transport pipes exited $rc, expected 2"
grep -q "auto, messages, shared" "$work/bad.log" || fail "--composite-transport pipes: allowed values not named"

((failures == 0)) && echo "composite transport: all cases alike"
exit $((failures > 0))
