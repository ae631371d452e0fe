#!/usr/bin/python3
"""Static checks of the deployment files (docs/deployment.md): docker/Dockerfile, .dockerignore,
docker/compose.yaml, docker/nginx/*.conf and the Kubernetes manifests in docker/k8s/ parse and
carry what the issue names. No cluster runs here, so this is what checks the manifests; with
nginx installed it also runs `nginx -t` on the proxy's ConfigMap as a pod would see it.

Usage: manifests_test.py [--root REPO]      (needs python3-yaml; exit 0 ok, 1 failures)
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

import yaml  # Debian's python3-yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import deploy_util as du  # noqa: E402

STATE_DIR = "/var/lib/shiptwin/state"


def read(root, rel):
    with open(os.path.join(root, rel)) as f:
        return f.read()


def server_flags(root):
    """Flag names from the server's flag table (server/config.cpp)."""
    return set(re.findall(r'\{"([a-z][a-z-]*)", Kind::', read(root, "server/config.cpp")))


def server_idle_timeout_s(root, pod_container=None):
    """The replicas' --idle-timeout-s: the container's value, else the server's default."""
    if pod_container is not None and flag_value(pod_container, "idle-timeout-s") is not None:
        return float(flag_value(pod_container, "idle-timeout-s"))
    m = re.search(r'\{"idle-timeout-s".*?"[^"]*\((\d+(?:\.\d+)?)\)"\}', read(root, "server/config.cpp"), re.S)
    return float(m.group(1)) if m else None


def ws_idle_timeout_s(root):
    m = re.search(r"kIdleTimeout\s*=\s*std::chrono::seconds\((\d+)\)",
                  read(root, "server/ws_session_base.h"))
    return int(m.group(1)) if m else None


def seconds(text):
    """'20s', '1m30s', '90' -> seconds."""
    text = str(text).strip()
    if re.fullmatch(r"\d+(\.\d+)?", text):
        return float(text)
    total, rest = 0.0, text
    for num, unit in re.findall(r"(\d+(?:\.\d+)?)(ms|s|m|h)", text):
        total += float(num) * {"ms": 0.001, "s": 1, "m": 60, "h": 3600}[unit]
        rest = rest.replace(num + unit, "", 1)
    if rest:
        raise ValueError(f"not a duration: {text}")
    return total


def quantity_mib(q):
    m = re.fullmatch(r"(\d+(?:\.\d+)?)(Ki|Mi|Gi|Ti|K|M|G)?", str(q))
    if not m:
        raise ValueError(f"not a memory quantity: {q}")
    scale = {None: 1 / 2**20, "Ki": 1 / 1024, "Mi": 1, "Gi": 1024, "Ti": 2**20,
             "K": 1e3 / 2**20, "M": 1e6 / 2**20, "G": 1e9 / 2**20}[m.group(2)]
    return float(m.group(1)) * scale


def millicores(q):
    q = str(q)
    return float(q[:-1]) if q.endswith("m") else float(q) * 1000


def flag_value(container, name):
    """A server flag as the container gives it: args (--name=v or --name v) over env."""
    args = container.get("args", []) or []
    for i, arg in enumerate(args):
        if arg.startswith(f"--{name}="):
            return arg.split("=", 1)[1]
        if arg == f"--{name}" and i + 1 < len(args):
            return args[i + 1]
    env_name = "SHIPTWIN_" + name.upper().replace("-", "_")
    for e in container.get("env", []) or []:
        if e.get("name") == env_name:
            return e.get("value")
    return None


def dockerfile_stages(text):
    """[(base, name, [(instruction, rest), ...])] with line continuations joined."""
    text = re.sub(r"\\\n", " ", text)
    stages = []
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        word, _, rest = line.partition(" ")
        word = word.upper()
        if word == "FROM":
            m = re.fullmatch(r"(\S+)(?:\s+AS\s+(\S+))?", rest.strip(), re.I)
            stages.append((m.group(1), m.group(2), []))
        elif stages:
            stages[-1][2].append((word, rest.strip()))
    return stages


def check_dockerfile(fail, root):
    stages = dockerfile_stages(read(root, "docker/Dockerfile"))
    fail.check(len(stages) >= 2, "Dockerfile is not multi-stage")
    fail.check(all(b == "debian:bookworm-slim" for b, _, _ in stages),
               f"every stage should be FROM debian:bookworm-slim: {[b for b, _, _ in stages]}")
    runs = " ".join(r for _, _, ins in stages[:-1] for w, r in ins if w == "RUN")
    fail.check("--preset release" in runs or "CMAKE_BUILD_TYPE=Release" in runs,
               "the build stage does not build Release")
    fail.check(re.search(r"ctest\b[^&;]*-L\s+unit", runs) is not None,
               "the build stage does not run the unit tests (ctest -L unit)")
    _, name, rt = stages[-1]
    d = {}
    for w, r in rt:
        d.setdefault(w, []).append(r)
    rt_runs = " ".join(d.get("RUN", []))
    fail.check(not re.search(r"build-essential|g\+\+|cmake|-dev\b", rt_runs),
               "the runtime stage installs build tools")
    user = (d.get("USER") or [""])[-1].split(":")[0]
    fail.check(user not in ("", "0", "root"), f"runtime USER is {user!r}")
    fail.check("8080" in " ".join(d.get("EXPOSE", [])), "no EXPOSE 8080")
    fail.check(any("--probe" in h and "http://127.0.0.1:8080/readyz" in h
                   for h in d.get("HEALTHCHECK", [])), "HEALTHCHECK is not --probe .../readyz")
    fail.check(d.get("STOPSIGNAL") == ["SIGTERM"], f"STOPSIGNAL is {d.get('STOPSIGNAL')}")
    fail.check(any(STATE_DIR in v for v in d.get("VOLUME", [])), f"{STATE_DIR} is not a VOLUME")
    env = " ".join(d.get("ENV", []))
    fail.check(re.search(r"SHIPTWIN_HOST=0\.0\.0\.0", env) is not None, "no SHIPTWIN_HOST=0.0.0.0")
    fail.check(f"SHIPTWIN_STATE_DIR={STATE_DIR}" in env, "SHIPTWIN_STATE_DIR is not the volume")
    copies = " ".join(d.get("COPY", []))
    fail.check("shiptwin-server" in copies and "web_static" in copies,
               "the runtime stage does not copy the server and the dashboard")
    ignore = [ln.strip() for ln in read(root, ".dockerignore").splitlines()
              if ln.strip() and not ln.startswith("#")]
    for must in ("build", "build-*", ".git"):
        fail.check(must in ignore, f".dockerignore does not exclude {must}")
    fail.check("node_modules" in ignore or "node_modules/*" in ignore,
               ".dockerignore does not exclude node_modules")


def check_compose(fail, root, flags):
    doc = yaml.safe_load(read(root, "docker/compose.yaml"))
    svc = (doc.get("services") or {}).get("shiptwin")
    if not fail.check(svc is not None, "compose.yaml has no shiptwin service"):
        return
    fail.check(any(str(p).endswith(":8080") for p in svc.get("ports", [])), "no port mapping to 8080")
    test = (svc.get("healthcheck") or {}).get("test", [])
    fail.check("--probe" in test and any("/readyz" in t for t in test), f"healthcheck is {test}")
    env = svc.get("environment") or {}
    fail.check(isinstance(env, dict) and env, "no configuration by environment")
    for k in env:
        fail.check(k.startswith("SHIPTWIN_") and k[9:].lower().replace("_", "-") in flags,
                   f"compose environment {k} is not a server flag")
    shutdown = float(env.get("SHIPTWIN_SHUTDOWN_TIMEOUT_S", 8))
    grace = seconds(svc.get("stop_grace_period", "10s"))
    fail.check(grace > shutdown, f"stop_grace_period {grace}s is not above --shutdown-timeout-s {shutdown}")
    fail.check(svc.get("stop_signal", "SIGTERM") == "SIGTERM", "stop_signal is not SIGTERM")
    vols = [str(v) for v in svc.get("volumes", [])]
    fail.check(any(v.endswith(":" + STATE_DIR) for v in vols), "the state volume is not mounted")
    named = [v.split(":")[0] for v in vols if v.endswith(":" + STATE_DIR)]
    fail.check(all(n in (doc.get("volumes") or {}) for n in named), "the state volume is not declared")


def check_nginx(fail, root):
    http = read(root, "docker/nginx/shiptwin-http.conf")
    proxy = read(root, "docker/nginx/shiptwin-proxy.conf")
    fail.check(re.search(r"map \$uri \$shiptwin_path_twin_key", http) is not None,
               "the twin's routing key is not mapped from $uri")
    path_map = re.search(r"map \$uri \$shiptwin_path_twin_key \{(.*?)\n\}", http, re.S)
    fail.check(path_map is not None and "+?)--" in path_map.group(1),
               "the routing key does not stop at the id's first '--' (forks would be lost)")
    key_map = re.search(r"map \$shiptwin_path_twin_key \$shiptwin_hash_key \{(.*?)\}", http, re.S)
    fail.check(key_map is not None and re.search(r"default\s+\$shiptwin_path_twin_key;", key_map.group(1)),
               "requests naming a twin do not hash on its routing key")
    rid = re.search(r"map \$request_id \$shiptwin_request_twin_id \{(.*?)\n\}", http, re.S)
    fail.check(rid is not None and "{24}" in rid.group(1),
               "the new twin id is not 24 digits of $request_id")
    create = re.search(r'map "\$request_method \$uri" \$shiptwin_create_key \{(.*?)\}', http, re.S)
    fail.check(create is not None
               and re.search(r'"POST /api/v1/twins"\s+\$shiptwin_request_twin_id;', create.group(1)),
               "POST /api/v1/twins does not hash on the id made from $request_id")
    fail.check(re.search(r'"POST /api/v1/twins"\s+\$shiptwin_request_twin_id;',
                         http[http.find("$shiptwin_new_twin_id"):]) is not None,
               "POST /api/v1/twins does not get the id made from $request_id as X-Twin-Id")
    fail.check(re.search(r"proxy_set_header\s+X-Twin-Id\s+\$shiptwin_new_twin_id;", proxy) is not None,
               "X-Twin-Id is not passed")
    fail.check(re.search(r"proxy_set_header\s+X-Request-Id\s+\$shiptwin_request_id;", proxy) is not None,
               "X-Request-Id is not passed through")
    fail.check(re.search(r"proxy_set_header\s+Upgrade\s+\$http_upgrade;", proxy) is not None
               and re.search(r"proxy_set_header\s+Connection\s+\$shiptwin_connection;", proxy) is not None
               and "proxy_http_version 1.1;" in proxy, "WebSocket upgrade headers missing")
    m = re.search(r"proxy_read_timeout\s+(\S+);", proxy)
    idle = ws_idle_timeout_s(root)
    fail.check(idle is not None, "cannot read the server's WebSocket idle timeout")
    if fail.check(m is not None, "no proxy_read_timeout") and idle:
        fail.check(seconds(m.group(1)) > idle,
                   f"proxy_read_timeout {m.group(1)} is not above the server's ping/idle time {idle}s")
    fail.check(re.search(r"proxy_next_upstream\s+off;", proxy) is not None,
               "proxy_next_upstream is not off (a twin would be looked for on another replica)")


def upstream_servers(conf):
    m = re.search(r"upstream\s+shiptwin_replicas\s*\{(.*?)\}", conf, re.S)
    if not m:
        return None, []
    body = m.group(1)
    return body, re.findall(r"^\s*server\s+(\S+?)(?:\s+([^;]*))?;", body, re.M)


def check_k8s(fail, root, flags):
    docs = []
    for f in ("statefulset.yaml", "proxy.yaml"):
        docs += [d for d in yaml.safe_load_all(read(root, f"docker/k8s/{f}")) if d]
    kust = yaml.safe_load(read(root, "docker/k8s/kustomization.yaml"))
    fail.check(sorted(kust.get("resources", [])) == ["proxy.yaml", "statefulset.yaml"],
               "kustomization.yaml does not list both manifests")
    by_kind = {}
    for d in docs:
        fail.check({"apiVersion", "kind", "metadata"} <= set(d), f"a document lacks apiVersion/kind/metadata: {d.get('kind')}")
        by_kind.setdefault(d["kind"], []).append(d)
    sts = (by_kind.get("StatefulSet") or [None])[0]
    if not fail.check(sts is not None, "no StatefulSet"):
        return
    spec, pod = sts["spec"], sts["spec"]["template"]["spec"]
    labels = sts["spec"]["template"]["metadata"]["labels"]
    fail.check(spec["selector"]["matchLabels"].items() <= labels.items(), "StatefulSet selector does not match its pods")
    services = {s["metadata"]["name"]: s for s in by_kind.get("Service", [])}
    headless = services.get(spec.get("serviceName"))
    fail.check(headless is not None and headless["spec"].get("clusterIP") == "None",
               "serviceName is not a headless Service")
    if headless:
        fail.check(headless["spec"]["selector"].items() <= labels.items(), "the headless Service selects other pods")
    c = [x for x in pod["containers"] if x["name"] == "shiptwin"][0]
    fail.check((c.get("readinessProbe") or {}).get("httpGet", {}).get("path") == "/readyz", "readiness is not /readyz")
    fail.check((c.get("livenessProbe") or {}).get("httpGet", {}).get("path") == "/livez", "liveness is not /livez")
    pre = ((c.get("lifecycle") or {}).get("preStop") or {})
    fail.check(bool(pre), "no preStop hook")
    pre_s = 0.0
    cmd = (pre.get("exec") or {}).get("command") or []
    if len(cmd) == 2 and cmd[0].endswith("sleep"):
        pre_s = float(cmd[1])
    elif "sleep" in pre:
        pre_s = float(pre["sleep"]["seconds"])
    drain = flag_value(c, "drain-delay-s")
    shutdown = float(flag_value(c, "shutdown-timeout-s") or 8)
    fail.check(drain is not None and float(drain) > 0, "no --drain-delay-s for the drain")
    if drain is not None:
        fail.check(float(drain) < shutdown, "--drain-delay-s is not below --shutdown-timeout-s")
    grace = pod.get("terminationGracePeriodSeconds", 30)
    fail.check(grace > pre_s + shutdown,
               f"terminationGracePeriodSeconds {grace} <= preStop {pre_s} + shutdown timeout {shutdown}")
    for e in c.get("env", []):
        fail.check(e["name"].startswith("SHIPTWIN_") and e["name"][9:].lower().replace("_", "-") in flags,
                   f"env {e['name']} is not a server flag")
    for arg in c.get("args", []):
        fail.check(arg.split("=")[0][2:] in flags, f"arg {arg} is not a server flag")
    sc = pod.get("securityContext", {})
    fail.check(sc.get("runAsNonRoot") is True, "pods are not runAsNonRoot")
    mounts = {m["name"]: m["mountPath"] for m in c.get("volumeMounts", [])}
    claims = [t["metadata"]["name"] for t in spec.get("volumeClaimTemplates", [])]
    fail.check(any(mounts.get(n) == STATE_DIR for n in claims), "the state dir is not a per-replica volume claim")

    # Resources from the measured figures.
    s = json.loads(read(root, "docker/k8s/sizing.json"))
    r = s["replica"]
    need_mib = r["max_twins"] * s["full_history"]["kib_rss_per_twin"] * r["headroom"] / 1024 + r["base_mib"]
    need_m = r["max_twins"] * s["cpu"]["millicores_per_twin"] * r["cpu_headroom"]
    req = (c.get("resources") or {}).get("requests", {})
    lim = (c.get("resources") or {}).get("limits", {})
    fail.check("memory" in req and quantity_mib(req["memory"]) >= need_mib,
               f"memory request {req.get('memory')} is below the {need_mib:.0f} MiB the figures give")
    fail.check("memory" in req and quantity_mib(req["memory"]) <= 1.5 * need_mib,
               f"memory request {req.get('memory')} is far above the {need_mib:.0f} MiB the figures give")
    fail.check("cpu" in req and millicores(req["cpu"]) >= need_m,
               f"cpu request {req.get('cpu')} is below the {need_m:.0f} m the figures give")
    fail.check("memory" in lim and quantity_mib(lim["memory"]) >= quantity_mib(req.get("memory", 0)),
               "memory limit below the request")
    fail.check(flag_value(c, "max-twins") == str(r["max_twins"]),
               f"SHIPTWIN_MAX_TWINS is {flag_value(c, 'max-twins')}, sized for {r['max_twins']}")
    fail.check(flag_value(c, "history-s") == str(r["history_s"]),
               f"SHIPTWIN_HISTORY_S is {flag_value(c, 'history-s')}, sized for {r['history_s']}")

    # One stable Service per replica, and the proxy's upstream lists exactly those, in order.
    n = spec["replicas"]
    for i in range(n):
        svc = services.get(f"shiptwin-replica-{i}")
        fail.check(svc is not None and svc["spec"]["selector"] ==
                   {"statefulset.kubernetes.io/pod-name": f"{sts['metadata']['name']}-{i}"},
                   f"no Service shiptwin-replica-{i} selecting pod {sts['metadata']['name']}-{i}")
    cms = {m["metadata"]["name"]: m for m in by_kind.get("ConfigMap", [])}
    cm = cms.get("shiptwin-nginx")
    if not fail.check(cm is not None, "no shiptwin-nginx ConfigMap"):
        return
    data = cm["data"]
    for f in ("shiptwin-http.conf", "shiptwin-proxy.conf"):
        fail.check(data.get(f) == read(root, f"docker/nginx/{f}"),
                   f"ConfigMap {f} differs from docker/nginx/{f} (copy the file into proxy.yaml)")
    body, servers = upstream_servers(data.get("upstream.conf", ""))
    fail.check(body is not None and re.search(r"hash\s+\$shiptwin_hash_key\s+consistent;", body),
               "upstream does not hash $shiptwin_hash_key consistent")
    fail.check([s_[0] for s_ in servers] == [f"shiptwin-replica-{i}:8080" for i in range(n)],
               f"upstream servers {servers} are not the {n} replicas in order")
    fail.check(all("max_fails=0" in (opt or "") for _, opt in servers),
               "an upstream server lacks max_fails=0 (nginx would send its twins elsewhere)")
    ka = re.search(r"keepalive_timeout\s+(\S+);", body or "")
    idle = server_idle_timeout_s(root, pod_container=c)
    fail.check(ka is not None and idle is not None and seconds(ka.group(1)) < idle,
               f"upstream keepalive_timeout {ka.group(1) if ka else None} is not below the "
               f"replicas' --idle-timeout-s {idle}")
    dep = [d for d in by_kind.get("Deployment", []) if d["metadata"]["name"] == "shiptwin-proxy"]
    if fail.check(bool(dep), "no shiptwin-proxy Deployment"):
        pspec = dep[0]["spec"]["template"]["spec"]
        fail.check(any("nginx" in x["image"] for x in pspec["containers"]), "the proxy is not nginx")
        keys = {it["key"] for v in pspec.get("volumes", [])
                if (v.get("configMap") or {}).get("name") == "shiptwin-nginx"
                for it in v["configMap"].get("items", [])}
        fail.check(keys == set(data), f"the proxy mounts ConfigMap keys {sorted(keys)}, not {sorted(data)}")
    nginx = shutil.which("nginx") or ("/usr/sbin/nginx" if os.path.exists("/usr/sbin/nginx") else None)
    if nginx:
        nginx_t(fail, nginx, data, dep[0] if dep else None)
    else:
        print("nginx not installed: the ConfigMap was not checked with nginx -t")


def nginx_t(fail, nginx, data, dep):
    """Lays the ConfigMap out as the proxy pod mounts it (conf.d/ and shiptwin/ under a prefix,
    the replicas' names replaced by loopback so they resolve) and runs nginx -t on it."""
    work = tempfile.mkdtemp(prefix="shiptwin-k8s-nginx.")
    try:
        os.chmod(work, 0o755)
        paths = {}
        for v in dep["spec"]["template"]["spec"]["volumes"]:
            cmv = v.get("configMap") or {}
            if cmv.get("name") != "shiptwin-nginx":
                continue
            mount = [m["mountPath"] for m in dep["spec"]["template"]["spec"]["containers"][0]["volumeMounts"]
                     if m["name"] == v["name"]][0]
            for it in cmv["items"]:
                paths[it["key"]] = mount.replace("/etc/nginx", work) + "/" + it["path"]
        for key, path in paths.items():
            os.makedirs(os.path.dirname(path), exist_ok=True)
            text = data[key].replace("/etc/nginx", work)
            text = re.sub(r"shiptwin-replica-(\d+):8080", lambda m: f"127.0.0.{int(m.group(1)) + 1}:8080", text)
            with open(path, "w") as f:
                f.write(text)
        with open(os.path.join(work, "nginx.conf"), "w") as f:
            f.write(f"pid {work}/nginx.pid;\nevents {{}}\nhttp {{\n    include {work}/conf.d/*.conf;\n}}\n")
        r = subprocess.run([nginx, "-t", "-p", work, "-c", f"{work}/nginx.conf", "-e", f"{work}/error.log",
                            "-g", f"error_log {work}/error.log;"],
                           capture_output=True, text=True, timeout=30)
        fail.check(r.returncode == 0, f"nginx -t on the ConfigMap failed: {(r.stdout + r.stderr).strip()}")
        if r.returncode == 0:
            print("nginx -t accepts the proxy ConfigMap as mounted in the pod")
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", default=os.getcwd())
    root = os.path.abspath(ap.parse_args().root)
    fail = du.Failures()
    flags = server_flags(root)
    fail.check({"host", "port", "state-dir", "drain-delay-s"} <= flags, "cannot read the server's flags")
    check_dockerfile(fail, root)
    check_compose(fail, root, flags)
    check_nginx(fail, root)
    check_k8s(fail, root, flags)
    if not fail.items:
        print("deployment files: Dockerfile, compose.yaml, nginx routing and Kubernetes manifests "
              "carry what docs/deployment.md describes")
    return fail.report()


if __name__ == "__main__":
    sys.exit(main())
