#!/usr/bin/env bash
# A Ray cluster of two hosts on one machine, as README "Many machines: Ray"
# starts one: network namespaces h1 (10.9.0.1, the head node) and h2
# (10.9.0.2, a second node) joined by a veth pair, token authentication on,
# each node's own temp dir. Then, all driven from h1:
#   1. stress on 4096 harsh rides locally (no Ray), as the reference;
#   2. the same through the cluster with the head node alone (1 CPU);
#   3. the same with h2 joined (1 CPU each): twice the CPUs, and the reports
#      must equal the local one byte for byte;
#   4. RLlib PPO (16 384 env-steps, two validations) driven from h1 with its
#      env runner on h2 (the head node now offers no CPUs);
#   5. the same training on a local runtime: the validation rows must match.
# Prints rides/s for 2 and 3, which node ran what, and the comparisons.
#
# Needs root (ip netns) and iproute2; run after `make develop`:
#   sudo tools/netns_cluster.sh [VENV]      (VENV defaults to .venv)
# Writes to out/netns-cluster/. Removes the namespaces and stops Ray at exit.
set -euo pipefail

VENV=$(realpath "${1:-.venv}")
OUT=$(realpath -m "${OUT:-out/netns-cluster}")
RIDES=${RIDES:-4096}
BATCH=${BATCH:-512}
HEAD=10.9.0.1
PORT=6379
export RAY_AUTH_MODE=token RAY_worker_niceness=0
PATH="$VENV/bin:$PATH"

on_h1() { ip netns exec h1 env PATH="$PATH" "$@"; }
on_h2() { ip netns exec h2 env PATH="$PATH" "$@"; }

cleanup() {
  ray stop --force >/dev/null 2>&1 || true # every Ray process of the machine
  ip netns del h1 2>/dev/null || true
  ip netns del h2 2>/dev/null || true
}
trap cleanup EXIT
cleanup

ip netns add h1
ip netns add h2
ip link add veth-h1 type veth peer name veth-h2
ip link set veth-h1 netns h1
ip link set veth-h2 netns h2
ip -n h1 addr add "$HEAD/24" dev veth-h1
ip -n h2 addr add 10.9.0.2/24 dev veth-h2
for h in h1 h2; do
  ip -n $h link set lo up
  ip -n $h link set "veth-$h" up
done

rm -rf "$OUT" /tmp/ray-h1 /tmp/ray-h2
mkdir -p "$OUT"
# One token for the cluster (on real machines: copy ~/.ray/auth_token to each node).
RAY_AUTH_TOKEN=$(python3 -c 'import secrets; print(secrets.token_hex(32))')
export RAY_AUTH_TOKEN

stress() { # OUT_NAME [--ray ADDRESS]; prints the wall seconds
  local name=$1
  shift
  local start end
  start=$(date +%s.%N)
  on_h1 velogym stress --task ride --policy fuzzy-both --rides "$RIDES" --batch "$BATCH" \
    --out "$OUT/$name" "$@" >"$OUT/$name.log" 2>&1
  end=$(date +%s.%N)
  python3 -c "print(f'{$end - $start:.1f}')"
}

rate() { python3 -c "print(f'{$RIDES / $1:,.0f}')"; }

same_as_local() { # OUT_NAME
  local name=$1 verdict="identical"
  for f in report.json rides.csv; do
    cmp -s "$OUT/local/$f" "$OUT/$name/$f" || verdict="DIFFERENT ($f)"
  done
  diff -rq "$OUT/local/worst" "$OUT/$name/worst" >/dev/null || verdict="DIFFERENT (worst/)"
  echo "$verdict"
}

echo "== 1. local, no Ray"
t_local=$(stress local)
echo "   $RIDES rides in $t_local s: $(rate "$t_local") rides/s"

echo "== 2. the head node alone (h1, 1 CPU)"
on_h1 ray start --head --node-ip-address=$HEAD --port=$PORT --num-cpus=1 \
  --include-dashboard=false --temp-dir=/tmp/ray-h1 >"$OUT/head.log" 2>&1
t_one=$(stress one-node --ray $HEAD:$PORT)
echo "   $RIDES rides in $t_one s: $(rate "$t_one") rides/s; report vs local: $(same_as_local one-node)"

echo "== 3. h2 joins (1 CPU)"
on_h2 ray start --address=$HEAD:$PORT --node-ip-address=10.9.0.2 --num-cpus=1 \
  --temp-dir=/tmp/ray-h2 >"$OUT/node.log" 2>&1
on_h1 python - "$HEAD:$PORT" <<'EOF'
import sys, time, ray
ray.init(address=sys.argv[1], log_to_driver=False)
for _ in range(60):
    alive = [n["NodeManagerAddress"] for n in ray.nodes() if n["Alive"]]
    if len(alive) == 2:
        break
    time.sleep(1)
print("   nodes alive:", sorted(alive), "CPUs:", ray.cluster_resources().get("CPU"))
EOF
workers_before=$(find /tmp/ray-h2 -name 'worker-*.out' 2>/dev/null | wc -l)
t_two=$(stress two-nodes --ray $HEAD:$PORT)
workers_after=$(find /tmp/ray-h2 -name 'worker-*.out' 2>/dev/null | wc -l)
echo "   $RIDES rides in $t_two s: $(rate "$t_two") rides/s" \
  "($(python3 -c "print(f'{$t_one / $t_two:.2f}')")x one node);" \
  "report vs local: $(same_as_local two-nodes)"
echo "   worker processes started on h2: $((workers_after - workers_before))"

echo "== 4. RLlib PPO on a cluster whose head only coordinates (0 CPUs) and h2 (2 CPUs)"
ray stop --force >/dev/null 2>&1
on_h1 ray start --head --node-ip-address=$HEAD --port=$PORT --num-cpus=0 \
  --include-dashboard=false --temp-dir=/tmp/ray-h1 >>"$OUT/head.log" 2>&1
on_h2 ray start --address=$HEAD:$PORT --node-ip-address=10.9.0.2 --num-cpus=2 \
  --temp-dir=/tmp/ray-h2 >>"$OUT/node.log" 2>&1
train() { # OUT_NAME RUNNER [train options]
  local name=$1 runner=$2 start rc
  shift 2
  start=$(date +%s)
  $runner velogym train --task shift --algo ppo --backend rllib --env-runners 1 \
    --envs-per-runner 16 --steps 16384 --eval-every 8192 --seed 7 \
    --out "$OUT/$name" "$@" >"$OUT/$name.log" 2>&1 && rc=0 || rc=$?
  echo "   $name: exit $rc in $(($(date +%s) - start)) s"
}
train rllib-cluster on_h1 --ray $HEAD:$PORT
runner_on() { grep -l "EnvRunner" -r "$1" --include='worker-*.out' -s | wc -l; }
echo "   worker logs naming an EnvRunner: h1 $(runner_on /tmp/ray-h1), h2 $(runner_on /tmp/ray-h2)"
ray stop --force >/dev/null 2>&1

echo "== 5. the same training on a local runtime (no cluster)"
train rllib-local "env -u RAY_AUTH_MODE -u RAY_AUTH_TOKEN"
# The log without its wall-clock column: the validations of the same weights.
cut -d, -f1,3- "$OUT/rllib-local/log.csv" >"$OUT/rllib-local.val"
cut -d, -f1,3- "$OUT/rllib-cluster/log.csv" >"$OUT/rllib-cluster.val"
if cmp -s "$OUT/rllib-local.val" "$OUT/rllib-cluster.val"; then
  echo "   validation log rows: identical ($(($(wc -l <"$OUT/rllib-local.val") - 1)) rows)"
else
  echo "   validation log rows: DIFFERENT"
  diff "$OUT/rllib-local.val" "$OUT/rllib-cluster.val" || true
fi
