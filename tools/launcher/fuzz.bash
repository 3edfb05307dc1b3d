# `tools/wakesteer fuzz` (sourced by tools/wakesteer): the sanitizer build and its handler fuzz target,
# both the launcher's: the build comes first, and the target is a binary of that build.

FUZZ_HANDLERS=(sim_control yaw_command farm_measurements inflow_truth inflow_estimate yaw_rate_action sim_state)

# The handler fuzz target (tests/fuzz) in the sanitizer build: one JSON line a handler on stdout,
# each handler's log (violations, sanitizer reports, the processes' other messages) in
# build-asan/fuzz/HANDLER.log, without the routine "rejected ..." lines (tens of MB a run).
cmd_fuzz() {
  local inputs=1000000 seed=1 handlers=()
  while [ $# -gt 0 ]; do
    case "$1" in
      -h|--help)
        echo "usage: tools/wakesteer fuzz [--inputs N] [--seed S] [--handler NAME]..."
        echo "Builds build-asan/ (ASan + UBSan) and fuzzes every LCM handler of wakesteer-sim and"
        echo "wakesteer-controller in-process (memq://), N inputs each (default 1000000, seed 1); prints one"
        echo "JSON line a handler (inputs, rejects, commands checked, max |yaw|, inputs/s). Handlers:"
        echo "  ${FUZZ_HANDLERS[*]}"
        echo "Non-zero if any handler breaks a rule, crashes or trips a sanitizer."
        return 0 ;;
      --inputs|--seed|--handler)
        [ $# -ge 2 ] || die "fuzz: missing value after $1"
        case "$1" in
          --inputs) [[ "$2" =~ ^[1-9][0-9]{0,8}$ ]] || die "fuzz: --inputs: '$2' is not a whole number in [1, 999999999]"
                    inputs="$2" ;;
          --seed) [[ "$2" =~ ^[0-9]{1,15}$ ]] || die "fuzz: --seed: '$2' is not a whole number"; seed="$2" ;;
          --handler) [[ " ${FUZZ_HANDLERS[*]} " == *" $2 "* ]] || die "fuzz: --handler: unknown handler '$2'"
                     handlers+=("$2") ;;
        esac
        shift ;;
      *) die "fuzz: unknown option '$1'" ;;
    esac
    shift
  done
  [ ${#handlers[@]} -gt 0 ] || handlers=("${FUZZ_HANDLERS[@]}")
  ensure_setup
  cmd_build --sanitize >&2
  local bin="${BUILD_DIR}-asan/tests/fuzz/wakesteer-fuzz-handlers" logs="${BUILD_DIR}-asan/fuzz" h rc=0 status t0=$SECONDS
  mkdir -p "$logs"
  for h in "${handlers[@]}"; do
    status=0  # the fuzz target's (pipefail): stdout to ours, stderr through the filter into the log
    { UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" "$bin" --handler "$h" --inputs "$inputs" --seed "$seed" 2>&1 >&3 |
        { grep -vE '^wakesteer-(sim|controller): rejected ' || true; } > "$logs/$h.log"; } 3>&1 || status=$?
    if [ "$status" -ne 0 ]; then
      note "fuzz: $h FAILED (exit $status); the end of $logs/$h.log:"
      tail -n 40 "$logs/$h.log" >&2
      rc=1
    fi
  done
  note "fuzz: ${#handlers[@]} handler(s), $inputs inputs each, $((SECONDS - t0)) s; logs in $logs"
  return "$rc"
}

