#!/bin/sh
# check_policy_symbols.sh NM ARCHIVE...: fail (exit 1, naming them) when an archive defines one of the
# tool side's functions (the WSPOLICY file, the C emitter, the random networks) or calls a file
# function of libc — what the controller's core and a firmware build must not link.
nm=$1
shift
found=$("$nm" -g "$@" | grep -E ' [TU] (policy_load_file|policy_save_file|policy_checksum|policy_crc32|policy_write_c_source|policy_init_random|fopen|fwrite|fread)$')
if [ -n "$found" ]; then
  echo "tool-side symbols in $*:"
  echo "$found"
  exit 1
fi
echo "no tool-side symbols in $*"
