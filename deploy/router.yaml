# The router: HAProxy in front of the mcmot replicas, hashing every session's requests on its
# id (consistent hashing) over the pods of the headless Service `mcmot`. Clients talk to the
# Service `mcmot-router`. See deploy/README.md ("Sessions and replicas").
apiVersion: v1
kind: ConfigMap
metadata:
  name: mcmot-router
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: router
data:
  # deploy/haproxy.cfg verbatim (tests/deploy_manifests.rs keeps them equal; scripts/cluster.sh
  # runs the same file locally).
  haproxy.cfg: |
    # The router in front of the mcmot replicas: HAProxy, hashing every request about a session
    # on that session's id (consistent hashing), so a session keeps landing on the replica that
    # already holds it in memory. With the shared session store (Redis) any replica can answer any
    # session; the hashing only spares the store reads of a session moving between replicas.
    #
    # One file for both uses (deploy/README.md):
    # - Kubernetes (deploy/router.yaml mounts this file from a ConfigMap): MCMOT_REPLICAS_DNS names
    #   the headless Service, whose pods fill the server-template's slots through DNS.
    # - scripts/cluster.sh: MCMOT_REPLICAS_DNS unset; it appends one `server` line per local
    #   replica, which belong to the backend below since it is this file's last section.
    # Variables: MCMOT_PROXY_LISTEN (bind address, e.g. :8080), MCMOT_REPLICAS_DNS (host:port),
    # MCMOT_PROXY_ADMIN (optional: the runtime API's address, for cluster.sh's drains).

    global
        log stderr format raw local0 notice
        maxconn 2048
        # Room for a session's JSON (an inline calibration) when POST /v1/sessions is read for
        # the id it names.
        tune.bufsize 65536
    .if defined(MCMOT_PROXY_ADMIN)
        stats socket "${MCMOT_PROXY_ADMIN}" level admin
    .endif

    defaults
        mode http
        log global
        option httplog
        timeout connect 2s
        # A model step may wait behind others in a replica's queue.
        timeout server 60s
        timeout client 120s
        timeout http-request 60s
        timeout queue 10s
        timeout check 2s
        # A connection refused or reset before the request went out is tried again on another
        # replica; nothing else is (a POST that reached a replica may have been applied).
        retries 2
        retry-on conn-failure
        option redispatch 1
        # One request per server connection: a replica that closes its idle connections while
        # it drains (SIGTERM) never has a request sent on one of them.
        option http-server-close
        # The proxy's own errors in the service's error shape, with a Retry-After on the ones a
        # client should retry.
        http-error status 502 content-type application/json hdr retry-after 1 string "{\"error\":{\"code\":\"bad_gateway\",\"message\":\"the replica's answer was lost; retry the request\",\"field\":null}}"
        http-error status 503 content-type application/json hdr retry-after 1 string "{\"error\":{\"code\":\"no_replica\",\"message\":\"no mcmot replica is available; retry the request\",\"field\":null}}"
        http-error status 504 content-type application/json string "{\"error\":{\"code\":\"gateway_timeout\",\"message\":\"the replica did not answer in time\",\"field\":null}}"

    frontend mcmot
        bind "${MCMOT_PROXY_LISTEN}"
        # The proxy's own liveness, answered without a replica.
        monitor-uri /proxy/healthz
        acl create path /v1/sessions
        acl restore path /v1/sessions/restore
        acl one_session path_beg /v1/sessions/
        acl named var(txn.session_id) -m found
        acl has_header req.hdr(x-mcmot-session-id) -m found
        # /v1/sessions/{id} and everything under it: the id, whatever follows.
        http-request set-var(txn.session_id) path,field(4,/) if one_session !restore
        # Creation may name its id in the JSON body.
        http-request wait-for-body time 2s if METH_POST create
        http-request set-var(txn.session_id) req.body,json_query('$.session_id') if METH_POST create
        # Creation and restore: the header (a restore's id is in its binary body).
        http-request set-var(txn.session_id) req.hdr(x-mcmot-session-id) if !named has_header
        # A creation naming no id gets one here, so the replica it is hashed to now is the one
        # its later requests are hashed to (the server takes the header as a client-chosen id).
        http-request set-header x-mcmot-session-id %[uuid()] if METH_POST create !named
        http-request set-var(txn.session_id) req.hdr(x-mcmot-session-id) if METH_POST create !named
        default_backend mcmot

    resolvers k8s
        parse-resolv-conf
        hold valid 5s
        hold obsolete 5s

    # Last on purpose: scripts/cluster.sh appends its `server` lines here.
    backend mcmot
        # No id (the list, scenes, health, metrics): round robin.
        balance hash var(txn.session_id)
        hash-type consistent
        option httpchk
        http-check send meth GET uri /readyz
        http-check expect status 200
        # Health every 500 ms: a replica that fails twice (or refuses a connection) leaves the
        # ring; one good check brings it back.
        default-server check inter 500ms fall 2 rise 1 observe layer4 error-limit 1 on-error mark-down
    .if defined(MCMOT_REPLICAS_DNS)
        server-template mcmot 8 "${MCMOT_REPLICAS_DNS}" resolvers k8s init-addr none
    .endif
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mcmot-router
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: router
spec:
  # Two routers for availability. Each fills its server slots from DNS on its own, so two may
  # hash a session to different replicas; with the shared store that costs a store read, not
  # a wrong answer (README.md).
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
      annotations:
        # A new ConfigMap needs a new pod: `kubectl rollout restart deployment/mcmot-router`.
        mcmot/config: haproxy.cfg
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
        - name: haproxy
          image: haproxy:2.6.12
          imagePullPolicy: IfNotPresent
          # -db: in the foreground, logging to stderr (the config's `log stderr`).
          command: ["haproxy", "-db", "-f", "/usr/local/etc/haproxy/haproxy.cfg"]
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: MCMOT_PROXY_LISTEN
              value: ":8080"
            - name: POD_NAMESPACE
              valueFrom:
                fieldRef:
                  fieldPath: metadata.namespace
            # HAProxy's resolver uses no DNS search path: the Service's full name, in the
            # namespace the router runs in (the cluster domain is the default cluster.local).
            - name: MCMOT_REPLICAS_DNS
              value: "mcmot.$(POD_NAMESPACE).svc.cluster.local:8080"
          resources:
            requests:
              cpu: 250m
              memory: 128Mi
            limits:
              cpu: "1"
              memory: 256Mi
          # /proxy/healthz is HAProxy's own answer (monitor-uri), not a replica's.
          livenessProbe:
            httpGet:
              path: /proxy/healthz
              port: http
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /proxy/healthz
              port: http
            periodSeconds: 5
          lifecycle:
            # HAProxy stops at once on SIGTERM; meanwhile the pod leaves the Service.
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
              mountPath: /usr/local/etc/haproxy
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: mcmot-router
        - name: tmp
          emptyDir:
            sizeLimit: 16Mi
---
apiVersion: v1
kind: Service
metadata:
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
