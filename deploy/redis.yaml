# The shared session store: one Redis, which every mcmot replica reads a session from when it
# does not hold it and writes after every timestep (MCMOT_SERVE_STATE_STORE in mcmot.yaml).
# An append-only file on a PersistentVolume keeps the sessions across a Redis restart. See
# deploy/README.md ("Sessions and replicas"). For a managed Redis instead, drop this file and
# point MCMOT_SERVE_STATE_STORE at it.
apiVersion: v1
kind: Service
metadata:
  # Not `mcmot-serve*`: see mcmot.yaml's Service about variables the server would read.
  name: mcmot-redis
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: store
spec:
  # A ClusterIP: its address outlives the pod, so the replicas' connections find the new pod.
  selector:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: store
  ports:
    - name: redis
      port: 6379
      targetPort: redis
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: mcmot-redis
  labels:
    app.kubernetes.io/name: mcmot
    app.kubernetes.io/component: store
spec:
  serviceName: mcmot-redis
  # One writer: Redis replication is asynchronous, so a failover could lose the last
  # timesteps the replicas were told were saved.
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: mcmot
      app.kubernetes.io/component: store
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mcmot
        app.kubernetes.io/component: store
    spec:
      enableServiceLinks: false
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: redis
          image: redis:7.0.15
          imagePullPolicy: IfNotPresent
          # No snapshots (RDB); every write appended and synced each second. noeviction: a
          # full Redis refuses writes (the replicas answer 503 store_unavailable) rather
          # than dropping some session's state.
          command: ["redis-server"]
          args:
            - --port
            - "6379"
            - --dir
            - /data
            - --save
            - ""
            - --appendonly
            - "yes"
            - --appendfsync
            - everysec
            - --maxmemory
            - 768mb
            - --maxmemory-policy
            - noeviction
          ports:
            - name: redis
              containerPort: 6379
          resources:
            requests:
              cpu: 500m
              memory: 1Gi
            limits:
              cpu: "1"
              memory: 1Gi
          livenessProbe:
            tcpSocket:
              port: redis
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            exec:
              command: ["redis-cli", "ping"]
            periodSeconds: 5
            timeoutSeconds: 2
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 2Gi
---
# Only the mcmot replicas reach the store (where the cluster enforces NetworkPolicies).
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: mcmot-redis
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: mcmot
      app.kubernetes.io/component: store
  policyTypes: ["Ingress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: mcmot
              app.kubernetes.io/component: server
      ports:
        - port: redis
