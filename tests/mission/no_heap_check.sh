#!/bin/sh
# ctest unit.firmware_no_heap: no_heap_check.sh NM CC FIRMWARE_DIR FILE...
# The rule of firmware/: no heap ("no malloc in firmware, state lives in structs the caller
# owns"). Fails (1) when
#  - any FILE (the firmware libraries and the objects of the firmware programs built for this
#    host: archives or object files) references malloc, calloc, realloc, free, aligned_alloc,
#    posix_memalign, memalign, valloc, reallocarray, strdup or strndup (`NM -u`); or
#  - any C source or header under FIRMWARE_DIR (also the Cortex-M port, not built here) calls
#    one of them, with comments left out (CC -fpreprocessed -dD -E strips them and expands
#    nothing).
# A FILE without a single defined symbol fails too, so that a broken nm or an empty list
# cannot pass.
nm_bin="$1"; cc_bin="$2"; fw_dir="$3"; shift 3
heap='malloc|calloc|realloc|free|aligned_alloc|posix_memalign|memalign|valloc|reallocarray|strdup|strndup'
status=0
[ "$#" -gt 0 ] || { echo "FAIL: no files to check"; exit 1; }
for f in "$@"; do
  defined=$("$nm_bin" --defined-only "$f" 2>/dev/null | grep -c ' [TtDdBbRr] ')
  if [ "$defined" -eq 0 ]; then
    echo "FAIL: $f: no defined symbol (nm broken or empty file?)"
    status=1
    continue
  fi
  undef=$("$nm_bin" -u "$f") || { echo "FAIL: $nm_bin -u $f failed"; status=1; continue; }
  bad=$(printf '%s\n' "$undef" | grep -Ew "U ($heap)(@.*)?" | sort -u)
  if [ -n "$bad" ]; then
    echo "FAIL: $f references the heap:"
    printf '%s\n' "$bad" | sed 's/^/    /'
    # which members (archives) or which object
    "$nm_bin" -A -u "$f" | grep -Ew "U ($heap)(@.*)?" | sed 's/^/    at /'
    status=1
  else
    echo "ok: $f: no heap symbol ($defined defined symbols)"
  fi
done
n_src=0
n_bad=0
for src in $(find "$fw_dir" -name '*.c' -o -name '*.h' | sort); do
  n_src=$((n_src + 1))
  stripped=$("$cc_bin" -fpreprocessed -dD -E -P -x c "$src" 2>/dev/null) || {
    echo "FAIL: $cc_bin cannot read $src"; status=1; continue; }
  calls=$(printf '%s\n' "$stripped" | grep -E "(^|[^A-Za-z0-9_.>])($heap)[[:space:]]*\(")
  if [ -n "$calls" ]; then
    echo "FAIL: $src calls the heap (comments left out):"
    printf '%s\n' "$calls" | sed 's/^ */    /'
    n_bad=$((n_bad + 1))
    status=1
  fi
done
if [ "$n_src" -eq 0 ]; then
  echo "FAIL: no sources under $fw_dir"
  status=1
elif [ "$n_bad" -eq 0 ]; then
  echo "ok: $n_src sources under $fw_dir: no heap call outside comments"
else
  echo "FAIL: $n_bad of $n_src sources under $fw_dir call the heap"
fi
exit $status
