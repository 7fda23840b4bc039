# `mcmot serve` on Kubernetes: 3 server replicas sharing the session store (redis.yaml) and
# the headless Service the router (router.yaml) finds them through. Apply all three:
# kubectl -n NAMESPACE apply -f deploy/
# See deploy/README.md for how sessions are shared and pinned, probes and shutdown.
apiVersion: v1
kind: Service
metadata:
  # Kubernetes gives every pod variables named after each Service of its namespace
  # (<NAME>_SERVICE_HOST, <NAME>_PORT, ...). The server reads every MCMOT_SERVE_* variable as a
  # config key and refuses unknown ones, so a Service named `mcmot-serve` (or `mcmot-serve-x`)
  # would stop it from starting. Hence this name, and enableServiceLinks: false in the pods
  # for Services that others add to the namespace.
  name: mcmot
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: server
spec:
  # Headless: DNS answers one address per ready pod, so the router hashes sessions over pods.
  # A ClusterIP would let kube-proxy choose a pod per connection: still correct with the
  # shared store, but every timestep would read its session from Redis.
  clusterIP: None
  selector:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: server
  ports:
    - name: http
      port: 8080
      targetPort: http
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mcmot
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: server
spec:
  # Any replica answers any session (the shared store); the PodDisruptionBudget below lets
  # one of the three go at a time.
  replicas: 3
  strategy:
    type: RollingUpdate
    rollingUpdate:
      # A new replica is ready before an old one stops: no window without a server.
      maxSurge: 1
      maxUnavailable: 0
  selector:
    matchLabels:
      app.kubernetes.io/name: mcmot
      app.kubernetes.io/component: server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mcmot
        app.kubernetes.io/component: server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # See the Service's comment: no <SERVICE>_* variables, so none can look like config.
      enableServiceLinks: false
      automountServiceAccountToken: false
      # preStop sleep (10 s) + the server's shutdown deadline (shutdown_timeout_s, default
      # 30 s) + margin: the kubelet must not SIGKILL a replica that is still draining.
      terminationGracePeriodSeconds: 50
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: mcmot
          # Build with the repository's Dockerfile (CPU) or Dockerfile.cuda and push it to
          # your registry; replace this reference with that one.
          image: mcmot:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["mcmot"]
          args: ["--log-json", "serve", "--config", "configs/serve.toml"]
          workingDir: /opt/mcmot
          ports:
            - name: http
              containerPort: 8080
          env:
            # The bundled config listens on loopback; the probes and the router come from
            # outside the container.
            - name: MCMOT_SERVE_LISTEN
              value: "0.0.0.0:8080"
            # torch's threads: the CPU limit, not the node's core count.
            - name: MCMOT_THREADS
              value: "2"
            # Anything that wants a home directory writes to the emptyDir, not the image.
            - name: HOME
              value: /tmp
            # In-flight requests get this long after SIGTERM; the grace period covers it.
            - name: MCMOT_SERVE_SHUTDOWN_TIMEOUT_S
              value: "30"
            # The shared session store (redis.yaml): every timestep's state is written there
            # before its answer, and a replica loads a session it does not hold from it.
            - name: MCMOT_SERVE_STATE_STORE
              value: redis://mcmot-redis:6379/
            # A store slower than this answers 503 store_unavailable (with Retry-After).
            - name: MCMOT_SERVE_STATE_STORE_TIMEOUT_MS
              value: "2000"
            # API tokens (comma-separated) from the Secret `mcmot-auth`, when it exists: then
            # every /v1 route needs `Authorization: Bearer <token>`.
            - name: MCMOT_SERVE_AUTH_TOKENS
              valueFrom:
                secretKeyRef:
                  name: mcmot-auth
                  key: tokens
                  optional: true
            # The key snapshots are signed with and owners keyed by (at least 16 bytes), the
            # same for every replica, from the Secret `mcmot-auth` when it has one.
            - name: MCMOT_SERVE_SNAPSHOT_KEY
              valueFrom:
                secretKeyRef:
                  name: mcmot-auth
                  key: snapshot-key
                  optional: true
          resources:
            # Requests equal to limits: Guaranteed QoS, so the model worker is not throttled
            # or evicted first under node pressure.
            requests:
              cpu: "2"
              memory: 3Gi
            limits:
              cpu: "2"
              memory: 3Gi
          # The socket opens only once the model is loaded; until then liveness is not asked.
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            failureThreshold: 60
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          # Ready once the model worker runs; a dead worker takes the replica out of DNS.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          lifecycle:
            # SIGTERM comes after this: meanwhile the pod leaves the Service's DNS and the
            # router (DNS refresh 5 s) stops sending it new requests.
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
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
---
# Voluntary disruptions (node drains) take at most one of the 3 replicas at a time; its
# sessions go on from the store on the other two.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: mcmot
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: mcmot
      app.kubernetes.io/component: server
