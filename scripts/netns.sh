#!/bin/sh
# Run a command inside a private network namespace whose only interface is loopback (with
# multicast and a route for 224.0.0.0/4), so that Fast DDS discovery and udp_multicast stay on
# this machine. Needs root (unshare --net). Usage: scripts/netns.sh COMMAND [ARG...]
# Exit status 3 without root or unshare, else the command's.
if [ "$(id -u)" != 0 ] || ! unshare --net true 2>/dev/null; then
  echo "netns: a loopback-only network namespace needs root and unshare --net" >&2
  exit 3
fi
exec unshare --net -- sh -c 'ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec "$@"' sh "$@"
