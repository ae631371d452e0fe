# The nginx routing of "Past one machine" as a proxy Deployment (docs/deployment.md). NOT applied
# to a cluster (see statefulset.yaml). shiptwin-http.conf and shiptwin-proxy.conf below are
# docker/nginx/*.conf byte for byte, the files tests/deploy/scaleout_test.py runs against real
# replicas; tests/deploy/manifests_test.py fails when they differ (copy the files here after an
# edit). Only upstream.conf and server.conf are Kubernetes-specific.
# Every proxy pod hashes the same ids to the same replicas (same upstream list, same order), so
# the proxy Deployment can run more than one pod.
apiVersion: v1
kind: ConfigMap
metadata:
  name: shiptwin-nginx
  labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: proxy}
data:
  shiptwin-http.conf: |
    # shiptwin routing for nginx, http{} context (docs/deployment.md, "Past one machine").
    # Include it inside http{}, next to an `upstream shiptwin_replicas { hash $shiptwin_hash_key
    # consistent; server ...; }` block that lists the replicas, and include shiptwin-proxy.conf inside
    # the server{} that fronts them. Used as is by tests/deploy/scaleout_test.py and, copied
    # byte for byte, by the Kubernetes ConfigMap in docker/k8s/proxy.yaml (a test checks that).
    #
    # Placement: every twin lives on exactly one replica, chosen by consistent hashing (ketama) of
    # its routing key: its id up to the first "--", or the whole id when it has none. Requests name
    # the twin in the path, /api/v1/twins/{id}[/...], REST and WebSocket alike, so they all hash on
    # that key. POST /api/v1/twins has no id yet: nginx hashes the first 24 hex digits of its own
    # $request_id (96 random bits) and passes the same value as X-Twin-Id, which the server takes as
    # the new twin's id, so the twin is created where every later request for it will be sent. PUT
    # /api/v1/twins/{id} (client-chosen ids) hashes on the path like everything else. A fork runs
    # on its source's replica (the path names the source) and the server names it
    # "<source key>--<suffix>", so it stays reachable there.

    # The twin's routing key from the path ($uri: decoded, without the query string): the id up to
    # its first "--", else the whole id; "" when the path names no twin.
    map $uri $shiptwin_path_twin_key {
        "~^/api/v1/twins/(?<shiptwin_key>[^/]+?)--"  $shiptwin_key;
        "~^/api/v1/twins/(?<shiptwin_id>[^/]+)"      $shiptwin_id;
        default                                      "";
    }

    # The new twin's id on POST /api/v1/twins: 24 of $request_id's 32 hex digits, leaving room in
    # the 36 characters of an id for the "--<suffix>" of its forks.
    map $request_id $shiptwin_request_twin_id {
        "~^(?<shiptwin_rid>[0-9a-f]{24})"  $shiptwin_rid;
        default                            $request_id;
    }

    # The client, for requests that name no twin: the first X-Forwarded-For address when a load
    # balancer in front adds one, else the peer. Only decides which replica's fleet list a client sees.
    map $http_x_forwarded_for $shiptwin_client {
        "~^\s*(?<shiptwin_first>[^,\s]+)"  $shiptwin_first;
        default                            $remote_addr;
    }

    # The hash key. A twin's routing key when the path names one. POST /api/v1/twins: the new id
    # made from nginx's own $request_id, which is also sent as X-Twin-Id (below). Everything else
    # that names no twin (the fleet list, /api/v1/stream, the dashboard's files, /readyz, /metrics):
    # the client, so one client always talks to the same replica and its fleet list and multi-twin
    # stream agree.
    map "$request_method $uri" $shiptwin_create_key {
        "POST /api/v1/twins"  $shiptwin_request_twin_id;
        default               $shiptwin_client;
    }
    map $shiptwin_path_twin_key $shiptwin_hash_key {
        ""       $shiptwin_create_key;
        default  $shiptwin_path_twin_key;
    }

    # X-Twin-Id for the server: only on POST /api/v1/twins, and always nginx's own value (an empty
    # value sends no header, so a client's X-Twin-Id never reaches a replica it was not hashed to).
    map "$request_method $uri" $shiptwin_new_twin_id {
        "POST /api/v1/twins"  $shiptwin_request_twin_id;
        default               "";
    }

    # X-Request-Id: the client's when it sent one (passed through), else nginx's $request_id (whose
    # first 24 digits, on POST /api/v1/twins, are the new twin's id).
    map $http_x_request_id $shiptwin_request_id {
        ""       $request_id;
        default  $http_x_request_id;
    }

    # WebSocket: forward the upgrade; plain requests keep the upstream connection alive.
    map $http_upgrade $shiptwin_connection {
        default  upgrade;
        ""       "";
    }

    log_format shiptwin '$remote_addr [$time_local] "$request" $status $body_bytes_sent '
                        'request_id=$shiptwin_request_id key=$shiptwin_hash_key '
                        'upstream=$upstream_addr upstream_status=$upstream_status '
                        'request_time=$request_time';
  shiptwin-proxy.conf: |
    # shiptwin routing for nginx, server{} context: proxies everything to the `shiptwin_replicas`
    # upstream (see shiptwin-http.conf for the maps it uses and how placement works).

    location / {
        proxy_pass http://shiptwin_replicas;
        proxy_http_version 1.1;

        proxy_set_header Host               $host;
        proxy_set_header X-Request-Id       $shiptwin_request_id;
        proxy_set_header X-Twin-Id          $shiptwin_new_twin_id;
        proxy_set_header X-Forwarded-For    $proxy_add_x_forwarded_for;
        proxy_set_header X-Forwarded-Proto  $scheme;
        proxy_set_header Upgrade            $http_upgrade;
        proxy_set_header Connection         $shiptwin_connection;

        # The server pings a silent WebSocket after 10 s and drops it after 20 s without an answer
        # (server/ws_session_base.h, Beast's idle timeout); a paused twin sends no frames, so the
        # proxy must wait longer than that between two reads.
        proxy_read_timeout     60s;
        proxy_send_timeout     60s;
        proxy_connect_timeout  5s;

        # A twin lives on one replica only: never retry a request on another one (it would answer 404,
        # or worse, create a twin where nobody will look for it). A replica that is down answers 502
        # for its own twins until it is back; the others are unaffected.
        proxy_next_upstream off;

        # Telemetry frames go out as they come.
        proxy_buffering off;
    }
  upstream.conf: |
    # One entry per replica, in StatefulSet order, through its stable per-pod Service
    # (statefulset.yaml). max_fails=0: a replica that is down is never skipped for another one
    # (its twins answer 502 until it is back instead of 404 from a replica that lacks them).
    upstream shiptwin_replicas {
        hash $shiptwin_hash_key consistent;
        server shiptwin-replica-0:8080 max_fails=0;
        server shiptwin-replica-1:8080 max_fails=0;
        keepalive 32;
        # Below the server's --idle-timeout-s (30 s): nginx never reuses a connection the
        # replica is closing (with proxy_next_upstream off that would be a 502).
        keepalive_timeout 20s;
    }
  server.conf: |
    server {
        listen 8080;
        access_log /dev/stdout shiptwin;
        location = /nginx-healthz {
            access_log off;
            return 200 "ok\n";
        }
        include /etc/nginx/shiptwin/shiptwin-proxy.conf;
    }
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: shiptwin-proxy
  labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: proxy}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: proxy}
  template:
    metadata:
      labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: proxy}
    spec:
      # WebSockets stay open through the proxy; give them time to finish on a rollout.
      terminationGracePeriodSeconds: 30
      containers:
        - name: nginx
          # The tests ran against Debian 12's nginx 1.22.1; this is the same upstream version.
          image: nginx:1.22.1
          ports:
            - {name: http, containerPort: 8080}
          readinessProbe:
            httpGet: {path: /nginx-healthz, port: http}
            periodSeconds: 5
          livenessProbe:
            httpGet: {path: /nginx-healthz, port: http}
            periodSeconds: 10
          lifecycle:
            preStop:
              exec:
                # nginx -s quit: stop accepting, let open requests and streams finish.
                command: ["/bin/sh", "-c", "sleep 5; nginx -s quit; for i in $(seq 1 20); do [ -e /var/run/nginx.pid ] || break; sleep 1; done"]
          resources:
            requests: {cpu: 100m, memory: 64Mi}
            limits: {memory: 256Mi}
          volumeMounts:
            # The image's nginx.conf includes /etc/nginx/conf.d/*.conf inside http {}, in name
            # order: the maps and log format first, then the upstream, then the server.
            - name: config
              mountPath: /etc/nginx/conf.d
            - name: config-server
              mountPath: /etc/nginx/shiptwin
      volumes:
        - name: config
          configMap:
            name: shiptwin-nginx
            items:
              - {key: shiptwin-http.conf, path: 10-shiptwin-http.conf}
              - {key: upstream.conf, path: 20-upstream.conf}
              - {key: server.conf, path: 30-server.conf}
        - name: config-server
          configMap:
            name: shiptwin-nginx
            items:
              - {key: shiptwin-proxy.conf, path: shiptwin-proxy.conf}
---
# Put an Ingress or a LoadBalancer in front of this Service to publish the fleet.
apiVersion: v1
kind: Service
metadata:
  name: shiptwin-proxy
  labels: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: proxy}
spec:
  selector: {app.kubernetes.io/name: shiptwin, app.kubernetes.io/component: proxy}
  ports:
    - {name: http, port: 80, targetPort: http}
