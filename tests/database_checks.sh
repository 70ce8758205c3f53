# What the shell tests of the output path check a database against (sourced by
# tests/output_safety.sh and tests/disk_full.sh).

# A database of one image set: the files its manifest lists, sorted, against those
# present, and data.csv's rows against the images. Prints the image count.
complete_database() {
  local db="$1"
  [ -f "$db/.cinesched-database" ] || return 1
  local listed present
  listed=$(sed -n '/"files"/,/]/p' "$db/.cinesched-database" | grep -o '"[^"]*"' | tr -d '"' |
    grep -vx files | sort)
  present=$(ls -A "$db" | grep -vx .cinesched-database | sort)
  [ "$listed" = "$present" ] || return 1
  local rows images
  rows=$(tail -n +2 "$db/data.csv" | wc -l)
  images=$(ls "$db" | grep -c '^image_')
  [ "$rows" -eq "$images" ] || return 1
  echo "$rows"
}

# A database of policies (--policy all): the manifest's layout, exactly the seven
# databases and speedup.csv (a row per policy), each database complete with the same
# image count. Prints that count.
policies="adaptive.cdb multi-composite.cdb no-gather.cdb pipelined.cdb render-composite-overlap.cdb render-then-composite.cdb speedup.csv traditional.cdb"
complete_set() {
  local set="$1" rows="" r db
  grep -q '"layout": "policies"' "$set/.cinesched-database" 2>/dev/null || return 1
  [ "$(ls -A "$set" | grep -vx .cinesched-database | sort | tr '\n' ' ')" = "$policies " ] || return 1
  for db in "$set"/*.cdb; do
    r=$(complete_database "$db") || return 1
    [ -z "$rows" ] || [ "$r" = "$rows" ] || return 1
    rows=$r
  done
  [ "$(tail -n +2 "$set/speedup.csv" | wc -l)" -eq 7 ] || return 1
  echo "$rows"
}
