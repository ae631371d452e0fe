# shiptwin replicas on Kubernetes (docs/deployment.md, "Kubernetes"). NOT applied to a cluster:
# no cluster runs where this was written; tests/deploy/manifests_test.py parses these files and
# checks what docs/deployment.md describes. Build and push the image first (docker/Dockerfile) and set `image:`.
#
# Each replica is a StatefulSet pod with its own volume (its twins' snapshots); the headless
# Service gives the pods stable identities, and one ClusterIP Service per pod gives the nginx
# proxy (proxy.yaml) a stable address per replica, so its consistent hash keeps sending every
# twin to the pod that holds it across pod restarts (a restarted pod gets a new IP).
# Changing `replicas` means changing the upstream list in proxy.yaml and adding or removing a
# shiptwin-replica-N Service here: see docs/deployment.md on what that does to placement.
apiVersion: v1
kind: Service
metadata:
  name: shiptwin
  labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
  ports:
    - {name: http, port: 8080, targetPort: http}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: shiptwin
  labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
spec:
  serviceName: shiptwin
  replicas: 2
  podManagementPolicy: Parallel
  updateStrategy: {type: RollingUpdate}
  selector:
    matchLabels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
  template:
    metadata:
      labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
    spec:
      # preStop 5 s + --shutdown-timeout-s 15 (which includes --drain-delay-s 5) = 20 s < 30 s,
      # so the final snapshot is written before the kubelet would send SIGKILL.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: shiptwin
          image: shiptwin:0.1.0
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT is shiptwin-server; these flags override the environment.
          args: ["--drain-delay-s=5", "--shutdown-timeout-s=15"]
          env:
            # Sized together with `resources` below (docker/k8s/sizing.json).
            - {name: SHIPTWIN_MAX_TWINS, value: "2000"}
            - {name: SHIPTWIN_HISTORY_S, value: "300"}
            # hardware_concurrency() sees the node's cores, not the pod's share.
            - {name: SHIPTWIN_SIM_THREADS, value: "2"}
            - {name: SHIPTWIN_SNAPSHOT_INTERVAL_S, value: "10"}
            - {name: SHIPTWIN_LOG_FORMAT, value: "json"}
            # The names clients reach the proxy by (nginx passes their Host on); any other Host
            # is 421. Set your Ingress host here. The kubelet's probes (Host: the pod IP) are
            # exempt: /livez and /readyz answer whatever the Host.
            - {name: SHIPTWIN_ALLOWED_HOSTS, value: "twins.example.org,localhost,127.0.0.1"}
          ports:
            - {name: http, containerPort: 8080}
          # /readyz answers 2xx only after the restore (and not while draining); the startup probe
          # gives a slow start (restoring 2000 twins) up to 60 s before liveness counts.
          startupProbe:
            httpGet: {path: /livez, port: http}
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: /livez, port: http}
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          lifecycle:
            # The drain: the pod leaves the Services' endpoints when it starts terminating; keep
            # serving at full readiness for 5 s while proxies and kube-proxy catch up, then the
            # kubelet sends SIGTERM and the server drains for --drain-delay-s (/readyz 503, still
            # serving), closes WebSockets with 1001, writes the final snapshot and exits 0.
            preStop:
              exec:
                command: ["/bin/sleep", "5"]
          # From measured figures (docker/k8s/sizing.json, docs/deployment.md "Sizing"):
          # memory 2000 twins x 980 KiB (engine + full 300 s history) x 1.25 + 64 MiB = 2457 MiB;
          # CPU 2000 twins x 0.137 millicores x 3 (subscribers, REST) = 823 m.
          resources:
            requests:
              cpu: 900m
              memory: 2496Mi
            limits:
              cpu: "2"
              memory: 3456Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: state, mountPath: /var/lib/shiptwin/state}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: state
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 1Gi
---
# One stable address per replica for the proxy's upstream list (proxy.yaml).
apiVersion: v1
kind: Service
metadata:
  name: shiptwin-replica-0
  labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
spec:
  selector: {statefulset.kubernetes.io/pod-name: shiptwin-0}
  ports:
    - {name: http, port: 8080, targetPort: http}
---
apiVersion: v1
kind: Service
metadata:
  name: shiptwin-replica-1
  labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
spec:
  selector: {statefulset.kubernetes.io/pod-name: shiptwin-1}
  ports:
    - {name: http, port: 8080, targetPort: http}
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: shiptwin
spec:
  maxUnavailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: replica}
