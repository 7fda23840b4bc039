#!/usr/bin/env bash
# A local mcmot cluster on 127.0.0.1: Redis (the shared session store), N `mcmot serve`
# replicas on it, and HAProxy in front with deploy/haproxy.cfg (the router Kubernetes runs),
# hashing each session's requests on its id. For tests and the soak (scripts/soak.sh).
#
#   scripts/cluster.sh up N       start everything; returns once all of it is ready
#   scripts/cluster.sh restart I  restart replica I gracefully (drained, SIGTERM, same port)
#   scripts/cluster.sh status     print the lines `up` printed
#   scripts/cluster.sh down       stop everything `up` started
#
# `up` and `restart` print one line per process: `proxy URL`, `replica I PID URL`,
# `redis PID URL`. Every replica gets the caller's MCMOT_SERVE_* variables (and MCMOT_THREADS,
# RUST_LOG) plus MCMOT_SERVE_LISTEN and MCMOT_SERVE_STATE_STORE; `up` records them, so
# `restart` and `down` work from another shell.
#
# Environment: MCMOT_BIN (default target/release/mcmot, else target/debug/mcmot),
# MCMOT_CLUSTER_DIR (state: pids, ports, logs; default ${TMPDIR:-/tmp}/mcmot-cluster),
# MCMOT_CLUSTER_WAIT_S (how long to wait for a process to be ready or to exit; default 120).
set -euo pipefail

REPO=$(cd "$(dirname "$0")/.." && pwd)
DIR=${MCMOT_CLUSTER_DIR:-${TMPDIR:-/tmp}/mcmot-cluster}
WAIT_S=${MCMOT_CLUSTER_WAIT_S:-120}
REDIS_BIN=${REDIS_SERVER:-redis-server}
HAPROXY_BIN=${HAPROXY:-haproxy}

usage() {
    cat >&2 <<EOF
usage: scripts/cluster.sh up N | restart I | status | down
  replicas run \$MCMOT_BIN (now: ${MCMOT_BIN:-unset}), else target/release/mcmot, else
  target/debug/mcmot; state and logs go to \$MCMOT_CLUSTER_DIR (now: $DIR)
EOF
    exit 2
}

die() {
    echo "cluster.sh: $*" >&2
    exit 1
}

# die, with the last lines of a process's log.
die_log() {
    local what=$1 log=$2
    {
        echo "cluster.sh: $what; the end of $log:"
        tail -n 30 "$log" 2>/dev/null || true
    } >&2
    exit 1
}

mcmot_bin() {
    if [ -n "${MCMOT_BIN:-}" ]; then
        [ -x "$MCMOT_BIN" ] || die "MCMOT_BIN=$MCMOT_BIN is not an executable"
        echo "$MCMOT_BIN"
    elif [ -x "$REPO/target/release/mcmot" ]; then
        echo "$REPO/target/release/mcmot"
    elif [ -x "$REPO/target/debug/mcmot" ]; then
        echo "$REPO/target/debug/mcmot"
    else
        die "no mcmot binary: set MCMOT_BIN, or cargo build (target/release or target/debug)"
    fi
}

# Running: a zombie (exited, not yet reaped by whoever adopted it) counts as gone.
alive() {
    local state
    state=$(awk '{print $3}' "/proc/$1/stat" 2>/dev/null) || return 1
    [ -n "$state" ] && [ "$state" != Z ]
}

# A port nothing listens on, below Linux's ephemeral range (32768-60999) so no outgoing
# connection holds it either, and not one of this cluster's.
free_port() {
    local port
    for _ in $(seq 200); do
        port=$((20000 + RANDOM % 12000))
        grep -qx "$port" "$DIR/ports" 2>/dev/null && continue
        if ! (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
            echo "$port" >>"$DIR/ports"
            echo "$port"
            return
        fi
    done
    die "no free port found on 127.0.0.1"
}

# Starts a command detached: its own session, stdin from /dev/null, output to $log, so it
# holds none of the caller's descriptors (a caller reading our output is not kept waiting).
# Prints its pid.
spawn() {
    local log=$1
    shift
    setsid "$@" </dev/null >>"$log" 2>&1 &
    echo $!
}

http_ok() { curl -fsS -o /dev/null --max-time 2 "$1" 2>/dev/null; }

# Bounded: a stopped (SIGSTOP) Redis accepts connections but never answers.
redis_pong() { [ "$(timeout 2 redis-cli -h 127.0.0.1 -p "$1" ping 2>/dev/null)" = PONG ]; }

# Waits until `$check` succeeds, while pid lives, for at most WAIT_S.
wait_ready() {
    local what=$1 pid=$2 log=$3
    shift 3
    local deadline=$((SECONDS + WAIT_S))
    until "$@"; do
        alive "$pid" || die_log "$what (pid $pid) exited before it was ready" "$log"
        [ "$SECONDS" -lt "$deadline" ] || die_log "$what (pid $pid) not ready after ${WAIT_S}s" "$log"
        sleep 0.2
    done
}

# SIGTERM, then SIGKILL if it has not exited within WAIT_S.
stop_pid() {
    local pid=$1 deadline=$((SECONDS + WAIT_S))
    alive "$pid" || return 0
    kill -TERM "$pid" 2>/dev/null || return 0
    # A stopped process (SIGSTOP, as a test pauses Redis) acts on SIGTERM only once resumed.
    kill -CONT "$pid" 2>/dev/null || true
    while alive "$pid"; do
        if [ "$SECONDS" -ge "$deadline" ]; then
            echo "cluster.sh: pid $pid still running ${WAIT_S}s after SIGTERM; SIGKILL" >&2
            kill -KILL "$pid" 2>/dev/null || true
            break
        fi
        sleep 0.1
    done
}

# The runtime API (a TCP socket on 127.0.0.1): one command, its answer on stdout.
proxy_admin() {
    local port
    port=$(cat "$DIR/admin.port")
    (
        exec 4<>"/dev/tcp/127.0.0.1/$port"
        printf '%s\n' "$1" >&4
        timeout 5 cat <&4
    ) || die "the proxy's runtime API (127.0.0.1:$port) did not answer: $1"
}

start_replica() {
    local i=$1 port=$2 log pid
    log="$DIR/replica-$i.log"
    # Only the recorded environment decides the replica's settings, whoever calls us.
    while IFS= read -r name; do unset "$name"; done < <(compgen -e | grep '^MCMOT_SERVE_' || true)
    # shellcheck source=/dev/null
    source "$DIR/replica.env"
    : >"$log"
    pid=$(MCMOT_SERVE_LISTEN="127.0.0.1:$port" \
        MCMOT_SERVE_STATE_STORE="redis://127.0.0.1:$(cat "$DIR/redis.port")/" \
        spawn "$log" "$(cat "$DIR/mcmot.bin")" serve --config "$REPO/configs/serve.toml")
    echo "$pid" >"$DIR/replica-$i.pid"
    echo "$port" >"$DIR/replica-$i.port"
    wait_ready "replica $i" "$pid" "$log" http_ok "http://127.0.0.1:$port/readyz"
}

replica_line() {
    echo "replica $1 $(cat "$DIR/replica-$1.pid") http://127.0.0.1:$(cat "$DIR/replica-$1.port")"
}

print_lines() {
    echo "proxy http://127.0.0.1:$(cat "$DIR/proxy.port")"
    local i
    for ((i = 1; i <= $(cat "$DIR/replicas"); i++)); do replica_line "$i"; done
    echo "redis $(cat "$DIR/redis.pid") redis://127.0.0.1:$(cat "$DIR/redis.port")/"
}

up() {
    local n=$1 i bin port pid
    [[ "$n" =~ ^[1-9][0-9]*$ ]] || usage
    command -v "$REDIS_BIN" >/dev/null || die "no $REDIS_BIN (apt-get install redis-server)"
    command -v "$HAPROXY_BIN" >/dev/null || die "no $HAPROXY_BIN (apt-get install haproxy)"
    bin=$(mcmot_bin)
    [ -e "$DIR/replicas" ] && die "$DIR holds a running cluster: scripts/cluster.sh down first"
    mkdir -p "$DIR/redis"
    : >"$DIR/ports"
    echo "$bin" >"$DIR/mcmot.bin"
    # The replicas' environment, replayed by every start (restart from another shell too).
    # Their sessions live in the cluster's Redis: a state_dir of the caller's is not theirs
    # (and a server takes one or the other).
    if [ -n "${MCMOT_SERVE_STATE_DIR:-}" ]; then
        echo "cluster.sh: ignoring MCMOT_SERVE_STATE_DIR; the replicas keep sessions in Redis" >&2
    fi
    {
        while IFS= read -r name; do
            printf 'export %s=%q\n' "$name" "${!name}"
        done < <(compgen -e | grep -E '^(MCMOT_SERVE_|MCMOT_THREADS$|RUST_LOG$)' |
            grep -v '^MCMOT_SERVE_STATE_DIR$' || true)
    } >"$DIR/replica.env"
    # From here on a failure leaves pids behind: `down` stops them.
    trap 'echo "cluster.sh: up failed; stopping what it started" >&2; down >/dev/null' EXIT

    port=$(free_port)
    pid=$(spawn "$DIR/redis.log" "$REDIS_BIN" --bind 127.0.0.1 --port "$port" \
        --save '' --appendonly no --dir "$DIR/redis" --protected-mode yes)
    echo "$pid" >"$DIR/redis.pid"
    echo "$port" >"$DIR/redis.port"
    echo "$n" >"$DIR/replicas"
    wait_ready redis "$pid" "$DIR/redis.log" redis_pong "$port"

    # All replicas start before any is waited for: they load the model side by side.
    for ((i = 1; i <= n; i++)); do
        port=$(free_port)
        (start_replica "$i" "$port") &
        echo $! >"$DIR/starting-$i"
    done
    for ((i = 1; i <= n; i++)); do
        wait "$(cat "$DIR/starting-$i")" || exit 1
        rm -f "$DIR/starting-$i"
    done

    cp "$REPO/deploy/haproxy.cfg" "$DIR/haproxy.cfg"
    for ((i = 1; i <= n; i++)); do
        echo "    server r$i 127.0.0.1:$(cat "$DIR/replica-$i.port")" >>"$DIR/haproxy.cfg"
    done
    port=$(free_port)
    echo "$port" >"$DIR/proxy.port"
    free_port >"$DIR/admin.port"
    pid=$(MCMOT_PROXY_LISTEN="127.0.0.1:$port" \
        MCMOT_PROXY_ADMIN="ipv4@127.0.0.1:$(cat "$DIR/admin.port")" \
        spawn "$DIR/proxy.log" "$HAPROXY_BIN" -db -f "$DIR/haproxy.cfg")
    echo "$pid" >"$DIR/proxy.pid"
    wait_ready proxy "$pid" "$DIR/proxy.log" http_ok "http://127.0.0.1:$port/healthz"
    trap - EXIT
    print_lines
}

restart() {
    local i=$1 pid port deadline
    [ -e "$DIR/replicas" ] || die "no cluster in $DIR"
    if ! [[ "$i" =~ ^[1-9][0-9]*$ ]] || [ "$i" -gt "$(cat "$DIR/replicas")" ]; then usage; fi
    pid=$(cat "$DIR/replica-$i.pid")
    port=$(cat "$DIR/replica-$i.port")
    # Drain first: the proxy sends r$i nothing new, and the requests it has in flight finish
    # before SIGTERM, so a rolling restart costs no client a retry.
    proxy_admin "set server mcmot/r$i state drain" >/dev/null
    deadline=$((SECONDS + WAIT_S))
    # `show stat` is CSV: proxy, server, queued, queue max, current sessions, ...
    while [ "$(proxy_admin "show stat" | awk -F, -v s="r$i" '$1 == "mcmot" && $2 == s {print $5}')" != 0 ]; do
        [ "$SECONDS" -lt "$deadline" ] || break
        sleep 0.1
    done
    stop_pid "$pid"
    start_replica "$i" "$port"
    proxy_admin "set server mcmot/r$i state ready" >/dev/null
    # Back in the ring only once the proxy's own check has seen it up.
    deadline=$((SECONDS + WAIT_S))
    until proxy_admin "show servers state mcmot" | awk -v s="r$i" '$4 == s {exit !($6 == 2)}'; do
        [ "$SECONDS" -lt "$deadline" ] || die_log "the proxy does not see replica $i up" "$DIR/proxy.log"
        sleep 0.1
    done
    replica_line "$i"
}

down() {
    local file
    [ -d "$DIR" ] || return 0
    # Replicas of an `up` that failed may still be starting.
    for file in "$DIR"/starting-*; do
        [ -e "$file" ] && kill "$(cat "$file")" 2>/dev/null
    done
    # The proxy first (no new requests), then the replicas, then the store they write to.
    for file in "$DIR"/proxy.pid "$DIR"/replica-*.pid "$DIR"/redis.pid; do
        [ -e "$file" ] || continue
        stop_pid "$(cat "$file")"
        rm -f "$file"
    done
    rm -f "$DIR"/*.port "$DIR/ports" "$DIR/replicas" "$DIR"/starting-*
}

case "${1:-}" in
    up) [ $# = 2 ] || usage; up "$2" ;;
    restart) [ $# = 2 ] || usage; restart "$2" ;;
    status) [ -e "$DIR/replicas" ] || die "no cluster in $DIR"; print_lines ;;
    down) [ $# = 1 ] || usage; down ;;
    *) usage ;;
esac
