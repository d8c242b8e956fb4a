#!/usr/bin/env bash
# A second host on this machine: a network namespace with its own address on
# a veth pair (this side 10.77.0.1, the namespace 10.77.0.2) and an sshd
# inside it, listening on the namespace's address only, that lets root in
# with a key made for it. roslaunch's <machine> then starts nodes "there"
# over ssh, as on a real second computer (same filesystem: the workspace is
# at the same path).
#
#   tools/second_host.sh start DIR   (root; installs openssh-server, iproute2 if missing)
#   tools/second_host.sh stop DIR
#
# start writes DIR/env_loader.sh (the workspace's environment with
# ROS_IP=10.77.0.2, for <machine env-loader=...>), adds the namespace's host
# key to ~/.ssh/known_hosts (roslaunch checks it) and, if root has no
# ~/.ssh/id_ed25519, makes one (roslaunch's ssh uses the user's keys).
set -euo pipefail
action="${1:?usage: tools/second_host.sh start|stop DIR}"
dir="$(mkdir -p "${2:?usage: tools/second_host.sh start|stop DIR}" && cd "$2" && pwd)"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
NS=rltsc_remote HOST_IF=rltsc0 NS_IF=rltsc1 HOST_IP=10.77.0.1 NS_IP=10.77.0.2

fail() { echo "second_host: $*" >&2; exit 1; }

stop() {
  if [ -f "$dir/sshd.pid" ]; then
    kill "$(cat "$dir/sshd.pid")" 2>/dev/null || true
    rm -f "$dir/sshd.pid"
  fi
  ip netns pids "$NS" 2>/dev/null | xargs -r kill 2>/dev/null || true
  ip link del "$HOST_IF" 2>/dev/null || true
  ip netns del "$NS" 2>/dev/null || true
  [ -f ~/.ssh/known_hosts ] && ssh-keygen -R "$NS_IP" >/dev/null 2>&1 || true
}

start() {
  [ "$(id -u)" -eq 0 ] || fail "needs root (ip netns, sshd)"
  local missing=()
  for package in openssh-server openssh-client iproute2; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null \
      || fail "could not install ${missing[*]}"
  fi
  stop
  ip netns add "$NS" || fail "cannot create network namespace $NS"
  ip link add "$HOST_IF" type veth peer name "$NS_IF"
  ip link set "$NS_IF" netns "$NS"
  ip addr add "$HOST_IP/24" dev "$HOST_IF"
  ip link set "$HOST_IF" up
  ip netns exec "$NS" ip addr add "$NS_IP/24" dev "$NS_IF"
  ip netns exec "$NS" ip link set "$NS_IF" up
  ip netns exec "$NS" ip link set lo up
  ip netns exec "$NS" ip route get "$HOST_IP" >/dev/null || fail "the namespace has no route to $HOST_IP"

  mkdir -p ~/.ssh /run/sshd
  chmod 700 ~/.ssh
  [ -f ~/.ssh/id_ed25519 ] || ssh-keygen -q -t ed25519 -N "" -f ~/.ssh/id_ed25519
  [ -f "$dir/host_key" ] || ssh-keygen -q -t ed25519 -N "" -f "$dir/host_key"
  cp ~/.ssh/id_ed25519.pub "$dir/authorized_keys"
  chmod 600 "$dir/authorized_keys"
  cat >"$dir/sshd_config" <<EOF
ListenAddress $NS_IP
HostKey $dir/host_key
PidFile $dir/sshd.pid
AuthorizedKeysFile $dir/authorized_keys
PermitRootLogin prohibit-password
PasswordAuthentication no
KbdInteractiveAuthentication no
UsePAM no
StrictModes no
AcceptEnv ROS_*
EOF
  ip netns exec "$NS" /usr/sbin/sshd -f "$dir/sshd_config" -E "$dir/sshd.log" || fail "sshd did not start ($dir/sshd.log)"
  for _ in $(seq 50); do
    ssh-keyscan -T 1 -t ed25519 "$NS_IP" 2>/dev/null | grep -q ed25519 && break
    sleep 0.2
  done
  ssh-keyscan -T 2 -t ed25519 "$NS_IP" 2>/dev/null >>~/.ssh/known_hosts || fail "sshd does not answer on $NS_IP"
  ssh -o BatchMode=yes "root@$NS_IP" true || fail "cannot log in to root@$NS_IP with ~/.ssh/id_ed25519"

  cat >"$dir/env_loader.sh" <<EOF
#!/usr/bin/env bash
# roslaunch <machine env-loader>: the workspace on the second host, its own address.
set +u
source "$ROOT/build/devel/setup.bash"
export ROS_IP=$NS_IP ROS_HOME="\${ROS_HOME:-$ROOT/build/ros_home}"
exec "\$@"
EOF
  chmod +x "$dir/env_loader.sh"
  echo "second_host: up: namespace $NS at $NS_IP (this side $HOST_IP), sshd for root; env loader $dir/env_loader.sh"
}

case "$action" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: tools/second_host.sh start|stop DIR" >&2; exit 2 ;;
esac
