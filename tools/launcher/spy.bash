# `tools/wakesteer spy` (sourced by tools/wakesteer): lcm-spy (Java) with the build's types, joined to
# an experiment's namespace.

# Not Debian's /usr/bin/lcm-spy: it passes -Xincgc, which no JVM since Java 9 accepts.
LCM_JAR="${WAKESTEER_LCM_JAR:-/usr/share/java/lcm.jar}"
JCHART2D_JAR=/usr/share/java/jchart2d.jar  # lcm-spy's charts; liblcm-java does not pull it in
JAVA_OPTS=(-Djava.net.preferIPv4Stack=true -Xmx256m)  # LCM's multicast is IPv4

spy_usage() {
  cat <<'EOF'
usage: tools/wakesteer spy [--list SECONDS] [--join PID | -- COMMAND [ARGS...]]
LCM's lcm-spy (Debian liblcm-java) with the build's WakeSteer types on its CLASSPATH
(build/lcm_types/java/wakesteer_msgs.jar), so every channel of a run shows decoded.
An experiment's processes talk inside a private network namespace, on a port of their own
(tools/wakesteer eval, train, ...): nothing outside it hears them, so spy joins it:
  --join PID       the namespace and LCM URL of process PID, a wakesteer-sim or -controller of
                   the run (e.g. a training in another terminal: --join "$(pgrep -n wakesteer-sim)")
  -- COMMAND...    run COMMAND (e.g. tools/wakesteer train --config ...) and join the first
                   simulator it starts; spy stops when COMMAND ends, with COMMAND's exit status
  (neither)        LCM_DEFAULT_URL as it is (runs that use it as given: sim, controller,
                   eval --share-url inside `tools/wakesteer netns`, --attach across hosts)
  --list SECONDS   no window: listen SECONDS, then one JSON line per channel (messages, type,
                   decoded = re-encodes to its own bytes, failed), the types found as lcm-spy does
The window needs an X display (DISPLAY): a local one (:0) works from inside the namespace, a TCP
one (ssh -X) does not: use --list there.
EOF
}

# The first wakesteer-sim among the descendants of $1 (the kernel's per-thread child lists).
descendant_sim() {
  local queue=("$1") pid
  while [ ${#queue[@]} -gt 0 ]; do
    pid="${queue[0]}"
    queue=("${queue[@]:1}")
    if [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = wakesteer-sim ]; then echo "$pid"; return 0; fi
    # shellcheck disable=SC2207
    queue+=($(cat /proc/"$pid"/task/*/children 2>/dev/null || true))
  done
  return 1
}

# lcm-spy (or the JSON listing, $1 = SECONDS) on URL $2, inside the network namespace of pid $3
# when given (and in its user namespace when that is not ours: an unprivileged run's).
spy_exec() {
  local list_s="$1" url="$2" pid="${3:-}" ns=()
  if [ -n "$pid" ]; then
    ns=(nsenter --target "$pid" --net)
    [ "$(readlink "/proc/$pid/ns/user")" = "$(readlink /proc/self/ns/user)" ] || ns+=(--user --preserve-credentials)
  fi
  if [ -n "$list_s" ]; then
    exec "${ns[@]}" java "${JAVA_OPTS[@]}" wakesteer_spy.ChannelList "$url" "$list_s"
  fi
  exec "${ns[@]}" java "${JAVA_OPTS[@]}" lcm.spy.Spy --lcm-url="$url"
}

spy_join() {
  local list_s="$1" pid="$2" url
  [ -r "/proc/$pid/environ" ] || die "spy: --join $pid: no such process of yours"
  url="$(tr '\0' '\n' < "/proc/$pid/environ" | sed -n 's/^LCM_DEFAULT_URL=//p' | head -n 1)"
  [ -n "$url" ] || die "spy: --join $pid: it has no LCM_DEFAULT_URL (give a wakesteer-sim or -controller of the run)"
  note "spy: process $pid's namespace, $url"
  spy_exec "$list_s" "$url" "$pid"
}

cmd_spy() {
  local list_s="" join="" cmd=()
  while [ $# -gt 0 ]; do
    case "$1" in
      -h|--help) spy_usage; return 0 ;;
      --list) [ $# -ge 2 ] && [[ "$2" =~ ^[0-9]+(\.[0-9]+)?$ ]] || die "spy: --list needs SECONDS"
              list_s="$2"; shift ;;
      --join) [ $# -ge 2 ] && [[ "$2" =~ ^[1-9][0-9]*$ ]] || die "spy: --join needs a process id"
              join="$2"; shift ;;
      --) shift; cmd=("$@"); break ;;
      *) die "spy: unknown option '$1'" ;;
    esac
    shift
  done
  [ -z "$join" ] || [ ${#cmd[@]} -eq 0 ] || die "spy: --join and -- COMMAND exclude each other"
  ensure_setup
  ensure_built
  local jar="$BUILD_DIR/lcm_types/java/wakesteer_msgs.jar"
  [ -f "$LCM_JAR" ] || die "spy: $LCM_JAR missing: install the Debian package liblcm-java (tools/wakesteer setup)"
  [ -n "$list_s" ] || [ -f "$JCHART2D_JAR" ] || die "spy: $JCHART2D_JAR missing: install the Debian package libjchart2d-java"
  [ -f "$jar" ] || die "spy: $jar was not built (needs a JDK and lcm.jar; see the CMake configure output)"
  command -v java >/dev/null || die "spy: no java: install the Debian package default-jdk"
  export CLASSPATH="$LCM_JAR:$JCHART2D_JAR:$jar${CLASSPATH:+:$CLASSPATH}"
  if [ -n "$join" ]; then
    spy_join "$list_s" "$join"
  elif [ ${#cmd[@]} -eq 0 ]; then
    [ -n "${LCM_DEFAULT_URL:-}" ] ||
      die "spy: no experiment to join: give --join PID, -- COMMAND, or set LCM_DEFAULT_URL (see spy --help)"
    spy_exec "$list_s" "$LCM_DEFAULT_URL"
  fi
  local cmd_pid sim="" spy_pid="" rc=0
  "${cmd[@]}" &
  cmd_pid=$!
  while [ -z "$sim" ] && kill -0 "$cmd_pid" 2>/dev/null; do
    sim="$(descendant_sim "$cmd_pid" || true)"
    [ -n "$sim" ] || sleep 0.2
  done
  if [ -n "$sim" ]; then
    spy_join "$list_s" "$sim" &
    spy_pid=$!
  else
    note "spy: ${cmd[0]} started no wakesteer-sim: nothing to spy on"
  fi
  wait "$cmd_pid" || rc=$?
  if [ -n "$spy_pid" ]; then  # a listing ends by itself; the window goes with the experiment
    [ -n "$list_s" ] || kill "$spy_pid" 2>/dev/null || true
    wait "$spy_pid" || true
  fi
  return "$rc"
}
