#!/usr/bin/env bash
# Writes the small mesh files of the CLI's mesh tests into DIR: one good
# file, and one of each kind of bad file render must refuse up front.
# Usage: make_mesh_files.sh DIR
set -eu
dir="$1"
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir"

header() {  # FORMAT VERTICES FACES
  printf 'ply\nformat %s 1.0\nelement vertex %s\nproperty float x\nproperty float y\nproperty float z\nelement face %s\nproperty list uchar int vertex_indices\nend_header\n' "$@"
}
# Little-endian float32 0, 1 and NaN; an int32 index; a face of three.
f0='\x00\x00\x00\x00' f1='\x00\x00\x80\x3f' fnan='\x00\x00\xc0\x7f'
i() { printf '\\x%02x\\x00\\x00\\x00' "$1"; }
face() { printf '\\x03%s%s%s' "$(i "$1")" "$(i "$2")" "$(i "$3")"; }
triangle="$f0$f0$f0$f1$f0$f0$f0$f1$f0"

{ header ascii 3 1; printf '0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n'; } >good.ply
{ header ascii 3 1; printf '0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n'; } >nan.ply
{ header binary_little_endian 3 1; printf "$f0$f0$f0$fnan$f0$f0$f0$f1$f0$(face 0 1 2)"; } >nan_binary.ply
{ header ascii 3 1; printf '0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n'; } >index.ply
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n' >index.obj
{ header ascii 3 5; printf '0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n'; } >claims_faces.ply
{ header binary_little_endian 3 200000000; printf "$triangle$(face 0 1 2)"; } >claims_binary.ply
# Two faces declared and written, the file then cut inside the second.
{ header binary_little_endian 3 2; printf "$triangle$(face 0 1 2)$(face 0 2 1)"; } >whole.ply
head -c $(($(wc -c <whole.ply) - 7)) whole.ply >truncated.ply && rm whole.ply
{ header ascii 3 0; printf '0 0 0\n1 0 0\n0 1 0\n'; } >no_faces.ply
printf 'v 0 0 0\nv 1 0 0\nl 1 2\n' >lines.obj
mkdir a_directory.ply
