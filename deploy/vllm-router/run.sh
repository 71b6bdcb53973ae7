#!/bin/sh
# vllm-router (PyPI vllm-router) in front of gta1 replicas: consistent hashing on the `x-session-id` header,
# so one screenshot's requests reach one replica and its 2nd..nth instructions hit that replica's caches;
# replicas whose /health is not 200 (loading, draining) are taken out by its health checks.
#
#   GTA1_REPLICAS="http://10.0.0.11:8000 http://10.0.0.12:8000 http://10.0.0.13:8000" \
#     deploy/vllm-router/run.sh --host 0.0.0.0 --port 8080
#
# tests/gateways.rs runs this script (with loopback replicas and its own port).
set -eu
: "${GTA1_REPLICAS:?set GTA1_REPLICAS to the replicas' URLs, space-separated}"
# shellcheck disable=SC2086  # one argument per URL
exec vllm-router \
  --worker-urls $GTA1_REPLICAS \
  --policy consistent_hash \
  --health-check-endpoint /health \
  --health-check-interval-secs 1 \
  --health-failure-threshold 1 \
  --request-timeout-secs 600 \
  "$@"
