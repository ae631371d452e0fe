"""What the Python benchmarks (bench/measured_bench.py, bench/streams_bench.py, bench/suite.py)
share; Python standard library only (/usr/bin/python3).

  Server               a shiptwin-server on 127.0.0.1, a free port (--port 0, the port read from
                       `listening http://HOST:PORT` on stdout), the caller's flags; its CPU and
                       RSS, HTTP requests, /metrics parsed; stopped with SIGTERM (then SIGKILL)
  create_twins         PUT many twins over a few keep-alive connections at once
  proc_cpu_s, proc_rss_kib   a process's CPU (utime + stime) and RSS from /proc
  parse_prometheus and the histogram helpers   Prometheus text exposition, bucket counts between
                       two scrapes, histogram_quantile

A bench imports it with its own folder first on sys.path, so that it works from any working
directory (scripts/bench.sh runs the benches from the repository's root):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import benchlib
"""
import http.client
import json
import math
import os
import re
import struct
import subprocess
import sys
import threading

CLK_TCK = os.sysconf("SC_CLK_TCK")


def log(msg):
    print(msg, file=sys.stderr, flush=True)



def ws_frame(payload, opcode=0x1):
    """A client WebSocket frame (RFC 6455 §5.2): FIN, `opcode`, masked with the all-zero key, so
    the payload goes out unchanged. For the raw-socket clients that keep their CPU low."""
    n = len(payload)
    if n < 126:
        head = struct.pack("!BB", 0x80 | opcode, 0x80 | n)
    elif n < 65536:
        head = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, n)
    else:
        head = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, n)
    return head + b"\0\0\0\0" + bytes(payload)


def loadavg():
    return [round(x, 2) for x in os.getloadavg()]


# ------------------------------------------------------------------------------------------------
# /proc


def proc_cpu_s(pid):
    """utime + stime of a process, in seconds (fields 14 and 15 of /proc/<pid>/stat)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()  # fields[0] is field 3 (the state)
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def proc_rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


# ------------------------------------------------------------------------------------------------
# the server


class Server:
    """`binary --host 127.0.0.1 --port 0 FLAGS...`; raises when it prints no port within
    ready_s seconds. stderr is kept (its last 50 lines, in .err) for the error message."""

    def __init__(self, binary, flags, ready_s=30):
        args = [binary, "--host", "127.0.0.1", "--port", "0", *flags]
        log("server: " + " ".join(args))
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, errors="replace")
        self.port = None
        self.err = []
        ready = threading.Event()

        def pump_out():
            for line in self.proc.stdout:
                m = re.match(r"listening http://\S+:(\d+)$", line.strip())
                if m:
                    self.port = int(m.group(1))
                    ready.set()

        def pump_err():
            for line in self.proc.stderr:
                self.err.append(line.rstrip())
                del self.err[:-50]

        threading.Thread(target=pump_out, daemon=True).start()
        threading.Thread(target=pump_err, daemon=True).start()
        if not ready.wait(ready_s):
            self.stop()
            raise RuntimeError("server did not start:\n" + "\n".join(self.err))

    def cpu_s(self):
        return proc_cpu_s(self.proc.pid)

    def rss_mib(self):
        return proc_rss_kib(self.proc.pid) / 1024

    def request(self, method, path, body=None, conn=None):
        """-> (status, body bytes); a JSON body when `body` is not None; over `conn` when given
        (kept open), else over a connection of its own."""
        own = conn is None
        conn = conn or http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
        try:
            headers = {"Content-Type": "application/json"} if body is not None else {}
            conn.request(method, path, body=json.dumps(body) if body is not None else None,
                         headers=headers)
            r = conn.getresponse()
            return r.status, r.read()
        finally:
            if own:
                conn.close()

    def json(self, method, path, body=None):
        status, data = self.request(method, path, body)
        if status >= 300:
            raise RuntimeError(f"{method} {path}: {status} {data[:300]!r}")
        return json.loads(data) if data else None

    def metrics(self):
        status, data = self.request("GET", "/metrics")
        if status != 200:
            raise RuntimeError(f"GET /metrics: {status}")
        return parse_prometheus(data.decode())

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


def create_twins(server, n, twin, what="twins", join_s=600, snippet=300, threads=4):
    """PUT /api/v1/twins/{id} with body for (id, body) = twin(i), i in 0..n-1, over `threads`
    keep-alive connections at once; raises ("N <what> not created") when any was refused."""
    errors = []

    def worker(k):
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
        try:
            for i in range(k, n, threads):
                tid, body = twin(i)
                status, data = server.request("PUT", f"/api/v1/twins/{tid}", body, conn=conn)
                if status not in (200, 201):
                    errors.append((i, status, data[:snippet]))
        finally:
            conn.close()

    ts = [threading.Thread(target=worker, args=(k,)) for k in range(threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(join_s)
    if errors:
        raise RuntimeError(f"{len(errors)} {what} not created, first: {errors[0]}")


# ------------------------------------------------------------------------------------------------
# Prometheus text: {"types": {family: type}, "samples": [(name, {labels}, value)]}

LINE = re.compile(r'^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{(.*)\})?\s+(\S+)')
LABEL = re.compile(r'([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\]|\\.)*)"')


def parse_prometheus(text):
    types, samples = {}, []
    for line in text.splitlines():
        if line.startswith("# TYPE "):
            parts = line.split()
            if len(parts) >= 4:
                types[parts[2]] = parts[3]
            continue
        if not line or line.startswith("#"):
            continue
        m = LINE.match(line)
        if not m:
            continue
        try:
            value = float(m.group(4))
        except ValueError:
            continue
        samples.append((m.group(1), dict(LABEL.findall(m.group(3) or "")), value))
    return {"types": types, "samples": samples}


def total(metrics, name, **match):
    """Sum of the samples of `name` whose labels include `match`."""
    return sum(v for n, labels, v in metrics["samples"]
               if n == name and all(labels.get(k) == want for k, want in match.items()))


def by_label(metrics, name, label):
    out = {}
    for n, labels, v in metrics["samples"]:
        if n == name:
            out[labels.get(label, "")] = out.get(labels.get(label, ""), 0.0) + v
    return out


def buckets(metrics, family):
    """{le: cumulative count} of a histogram family, summed over its other labels."""
    out = {}
    for n, labels, v in metrics["samples"]:
        if n == family + "_bucket" and "le" in labels:
            le = math.inf if labels["le"] == "+Inf" else float(labels["le"])
            out[le] = out.get(le, 0.0) + v
    return out


def bucket_window(b0, b1):
    """[(lower, upper, count)] between two scrapes of a histogram, each {le: cumulative count}."""
    rows, prev_le, prev_cum = [], 0.0, 0.0
    for le in sorted(b1):
        cum = b1[le] - b0.get(le, 0.0)
        rows.append((prev_le, le, cum - prev_cum))
        prev_le, prev_cum = le, cum
    return rows


def histogram_window(m0, m1, family):
    """[(lower, upper, count)] of the items observed between two parse_prometheus scrapes."""
    return bucket_window(buckets(m0, family), buckets(m1, family))


def histogram_quantile(rows, q):
    """Prometheus histogram_quantile over [(lower, upper, count)]; None without observations."""
    n_all = sum(r[2] for r in rows)
    if n_all <= 0:
        return None
    rank, below = q * n_all, 0.0
    for lo, hi, n in rows:
        if n > 0 and below + n >= rank:
            if hi == math.inf:
                return lo
            return lo + (hi - lo) * (rank - below) / n
        below += n
    return rows[-1][1]


def fraction_at_most(rows, bound):
    """The fraction of the observations in buckets whose upper bound is at most `bound` (+1e-12);
    None without observations."""
    n_all = sum(r[2] for r in rows)
    return sum(n for lo, hi, n in rows if hi <= bound + 1e-12) / n_all if n_all else None
