# The router: Envoy in front of the mcmot replicas, pinning every session to one replica by
# consistent hashing (ring hash) on the session id in the path /v1/sessions/{id}/... Clients
# talk to the Service `mcmot-router`. See deploy/README.md ("Sessions and replicas").
apiVersion: v1
kind: ConfigMap
metadata:
  name: mcmot-router
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: router
data:
  envoy.yaml: |
    # Admin on loopback only: it can stop Envoy, so nothing outside the pod reaches it.
    admin:
      address:
        socket_address: { address: 127.0.0.1, port_value: 9901 }
    static_resources:
      listeners:
        - name: http
          address:
            socket_address: { address: 0.0.0.0, port_value: 8080 }
          filter_chains:
            - filters:
                - name: envoy.filters.network.http_connection_manager
                  typed_config:
                    "@type": type.googleapis.com/envoy.extensions.filters.network.http_connection_manager.v3.HttpConnectionManager
                    stat_prefix: mcmot
                    # Uploads of up to max_body_bytes (64 MiB) of frames stream through.
                    stream_idle_timeout: 300s
                    route_config:
                      name: mcmot
                      virtual_hosts:
                        - name: mcmot
                          domains: ["*"]
                          routes:
                            # Restore (README.md): the id is in the body, which the
                            # router does not read, so the client names it in a header. Not
                            # hashing the path here keeps "restore" from being taken for an id.
                            - name: session-restore
                              match: { path: /v1/sessions/restore }
                              route:
                                cluster: mcmot
                                timeout: 60s
                                hash_policy:
                                  - header: { header_name: x-mcmot-session-id }
                            # Everything about one session: hash only its id, so /frames,
                            # /tracks and the session itself reach the same replica.
                            - name: session
                              match:
                                safe_regex: { regex: "/v1/sessions/[^/]+(/.*)?" }
                              route:
                                cluster: mcmot
                                # A model step may wait behind others in the server's queue.
                                timeout: 60s
                                hash_policy:
                                  - header:
                                      header_name: ":path"
                                      regex_rewrite:
                                        pattern: { regex: "^/v1/sessions/([^/?]+).*$" }
                                        substitution: "\\1"
                            # Creating a session, the list, scenes, health, metrics, the
                            # contract: no hash, so any ready replica.
                            - name: other
                              match: { prefix: / }
                              route:
                                cluster: mcmot
                                timeout: 60s
                    http_filters:
                      # The router's own probe; it answers 503 while Envoy drains.
                      - name: envoy.filters.http.health_check
                        typed_config:
                          "@type": type.googleapis.com/envoy.extensions.filters.http.health_check.v3.HealthCheck
                          pass_through_mode: false
                          headers:
                            - name: ":path"
                              string_match: { exact: /router/healthz }
                      - name: envoy.filters.http.router
                        typed_config:
                          "@type": type.googleapis.com/envoy.extensions.filters.http.router.v3.Router
      clusters:
        - name: mcmot
          # One host per address the headless Service `mcmot` answers (one per ready pod);
          # the short name resolves through the pod's DNS search path, in any namespace.
          type: STRICT_DNS
          dns_lookup_family: V4_PREFERRED
          dns_refresh_rate: 5s
          connect_timeout: 2s
          # Consistent hashing: adding or losing a replica moves only that replica's share
          # of sessions. Every router replica sees the same hosts and so builds the same ring.
          lb_policy: RING_HASH
          ring_hash_lb_config:
            minimum_ring_size: 1024
          common_lb_config:
            # Never send a session to a replica that fails /readyz, however few are left.
            healthy_panic_threshold: { value: 0 }
          health_checks:
            - timeout: 2s
              interval: 5s
              unhealthy_threshold: 2
              healthy_threshold: 1
              http_health_check:
                path: /readyz
          load_assignment:
            cluster_name: mcmot
            endpoints:
              - lb_endpoints:
                  - endpoint:
                      address:
                        socket_address: { address: mcmot, port_value: 8080 }
---
apiVersion: v1
kind: Service
metadata:
  # Not `mcmot-serve-*`: see the Service in mcmot.yaml (service links).
  name: mcmot-router
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: router
spec:
  selector:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: router
  ports:
    - name: http
      port: 80
      targetPort: http
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mcmot-router
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: router
spec:
  # Stateless: any router replica sends a session to the same server replica.
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: mcmot
      app.kubernetes.io/component: router
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mcmot
        app.kubernetes.io/component: router
    spec:
      enableServiceLinks: false
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: envoy
          image: envoyproxy/envoy:v1.37.2
          imagePullPolicy: IfNotPresent
          command: ["envoy"]
          # One worker per CPU of the limit; no hot restart, so no shared memory to write.
          args:
            - --config-path
            - /etc/envoy/envoy.yaml
            - --concurrency
            - "2"
            - --disable-hot-restart
          ports:
            - name: http
              containerPort: 8080
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
            limits:
              cpu: "2"
              memory: 256Mi
          readinessProbe:
            httpGet:
              path: /router/healthz
              port: http
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /router/healthz
              port: http
            periodSeconds: 10
            failureThreshold: 3
          lifecycle:
            # Leave the Service's endpoints before SIGTERM, which Envoy does not drain on.
            preStop:
              exec:
                command: ["sleep", "10"]
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/envoy
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: mcmot-router
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
