#!/usr/bin/env bash
# Healthy (exit 0) once the node that the entrypoint started is running and has joined its ROS
# domain: its process, named in the entrypoint's pid file, holds a UDP socket bound to one of the
# domain's RTPS ports (7400 + 250 d and up, which every DDS participant of domain d binds).
# Before that (still importing, or starting its participant), or once it has gone: exit 1, and why.
set -u
pidfile=${RAIL_ABS_NODE_PIDFILE:-/tmp/rail-abs-node.pid}
domain=${ROS_DOMAIN_ID:-0}
first=$((7400 + 250 * domain))
last=$((first + 249))

fail() { printf 'rail-abs healthcheck: %s\n' "$*" >&2; exit 1; }

pid=
[ -r "$pidfile" ] && read -r pid <"$pidfile"
[ -n "$pid" ] || fail "no node started: $pidfile is missing (the entrypoint writes it)"
[ -d "/proc/$pid" ] || fail "the node's process $pid is not running"

# the node's sockets, by inode (its fd links read "socket:[inode]")
declare -A sockets=()
for fd in "/proc/$pid/fd/"*; do
  target=$(readlink "$fd" 2>/dev/null) || continue
  case $target in
    'socket:['*']') inode=${target#socket:[}; sockets[${inode%]}]=1 ;;
  esac
done

# /proc/net/udp{,6}: local ADDRESS:PORT (hex) in field 2, the socket's inode in field 10
for table in /proc/net/udp /proc/net/udp6; do
  [ -r "$table" ] || continue
  while read -r _ local _ _ _ _ _ _ _ inode _; do
    port=$((16#${local##*:}))
    if ((port >= first && port <= last)) && [ -n "${sockets[$inode]:-}" ]; then
      exit 0
    fi
  done < <(tail -n +2 "$table")
done
fail "process $pid has not joined ROS domain $domain yet (no UDP port of $first-$last bound)"
