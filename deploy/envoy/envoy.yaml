# Envoy in front of three gta1 replicas (the llm-d / Gateway API data plane, here without Kubernetes):
# every request with the same `x-session-id` goes to the same replica (Maglev consistent hashing), so one
# screenshot's 2nd..nth instructions are served from that replica's image and prefix caches. Replicas whose
# /health is not 200 (loading, draining) leave the table at the next checks; only their keys move. The hash
# is bounded by load: a replica with more than twice the average requests in flight passes new ones to the
# next replica of the table, so one busy session cannot fill its replica while the others sit idle (at the
# agents' usual load, a request or two in flight per replica, nothing moves), and a 429 is retried on
# another replica. Only the API is routed (/v1/*, /call_llm, /mcp); /metrics, /health and
# the playground are the pods' own, for the scraper, the probes and the endpoint picker.
#
#   envoy -c deploy/envoy/envoy.yaml          # listens on 127.0.0.1:8080, admin on 127.0.0.1:9901
#
# tests/gateways.rs runs this file as it is, with the ports below replaced by the test's own.
admin:
  address: { socket_address: { address: 127.0.0.1, port_value: 9901 } }
static_resources:
  listeners:
  - name: gta1
    address: { socket_address: { address: 127.0.0.1, port_value: 8080 } }
    filter_chains:
    - filters:
      - name: envoy.filters.network.http_connection_manager
        typed_config:
          "@type": type.googleapis.com/envoy.extensions.filters.network.http_connection_manager.v3.HttpConnectionManager
          stat_prefix: gta1
          # Grounding a large screenshot on a CPU takes tens of seconds: no idle or stream timeout shorter
          # than gta1's own --request-timeout.
          stream_idle_timeout: 600s
          # A client has 30 s for its request line and headers, and an idle keep-alive connection closes
          # after 30 s (HAProxy's `timeout http-request`, gta1's --header-read-timeout).
          request_headers_timeout: 30s
          common_http_protocol_options: { idle_timeout: 30s }
          route_config:
            name: gta1
            virtual_hosts:
            - name: gta1
              domains: ["*"]
              routes:
              # The API only: /v1/*, GTA1's /call_llm and MCP's /mcp (the whole path, without its query, must
              # match).
              - match: { safe_regex: { regex: "/v1/.*|/call_llm|/mcp" } }
                route:
                  cluster: gta1
                  timeout: 600s
                  hash_policy:
                  - header: { header_name: x-session-id }
                  # A replica that vanished (killed, restarting) refuses the connection before the request
                  # is sent: such a request is safe to retry, on another replica. So is a 429 (gta1 refuses
                  # it before any work): once, elsewhere. Retries need the body kept: up to gta1's own
                  # --max-body-bytes (request_body_buffer_limit, below).
                  retry_policy:
                    retry_on: connect-failure,reset-before-request,retriable-status-codes
                    retriable_status_codes: [429]
                    num_retries: 2
                    retry_host_predicate:
                    - name: envoy.retry_host_predicates.previous_hosts
                      typed_config:
                        "@type": type.googleapis.com/envoy.extensions.retry.host.previous_hosts.v3.PreviousHostsPredicate
                    host_selection_retry_max_attempts: 5
                request_body_buffer_limit: 33554432
              # Everything else (/metrics, /health, the playground) is not the gateway's to serve.
              - match: { prefix: "/" }
                direct_response:
                  status: 404
                  body: { inline_string: "{\"error\":{\"message\":\"not served through the gateway\",\"type\":\"not_found\"}}" }
            # Debugging only: uncomment to name the replica that answered (its internal address) in every
            # response. Off by default: it tells clients the pods' addresses.
            # response_headers_to_add:
            # - header: { key: x-gta1-upstream, value: "%UPSTREAM_REMOTE_ADDRESS%" }
          http_filters:
          - name: envoy.filters.http.router
            typed_config:
              "@type": type.googleapis.com/envoy.extensions.filters.http.router.v3.Router
  clusters:
  - name: gta1
    type: STATIC
    connect_timeout: 1s
    # Maglev, not RING_HASH: Envoy rebuilds either over the healthy hosts when one leaves. A ring has a fixed
    # size, so the survivors get new points that take keys from each other (tests/gateways.rs saw kept
    # screenshots move with it); a Maglev table keeps all but ~1e-5 of the survivors' entries at this prime size.
    lb_policy: MAGLEV
    maglev_lb_config: { table_size: 1000003 }
    # With every replica unhealthy, answer 503 rather than send requests to replicas that said no. Bounded
    # load: a replica above 200 % of the average requests in flight takes no new ones while others have room.
    common_lb_config:
      healthy_panic_threshold: { value: 0 }
      consistent_hashing_lb_config: { hash_balance_factor: 200 }
    # Two failed checks 0.5 s apart take a replica out (a refused connection or a 503 fails at once), so a
    # killed or draining replica leaves within about a second; one slow answer on a busy machine does not.
    health_checks:
    - timeout: 1s
      interval: 0.5s
      unhealthy_threshold: 2
      healthy_threshold: 1
      # Checks keep their pace while a replica is unhealthy, so a restarted one returns within a second.
      no_traffic_interval: 0.5s
      unhealthy_interval: 0.5s
      http_health_check:
        path: /health
        # gta1 answers IP-literal Host headers (its DNS-rebinding guard); the cluster's name is not one.
        host: 127.0.0.1
    load_assignment:
      cluster_name: gta1
      endpoints:
      - lb_endpoints:
        - endpoint: { address: { socket_address: { address: 127.0.0.1, port_value: 8001 } } }
        - endpoint: { address: { socket_address: { address: 127.0.0.1, port_value: 8002 } } }
        - endpoint: { address: { socket_address: { address: 127.0.0.1, port_value: 8003 } } }
