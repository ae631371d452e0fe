// Column store of one twin's telemetry frames, ordered by seq, trimmed to the chart window.
// Live frames are appended; history from GET /telemetry and replays after `resume` are merged
// by seq, so a frame never appears twice and order never breaks. A reset (t_s going back while
// seq keeps counting, docs/api.md) starts a fresh record, because the x axis is t_s.

// The last seven are a measured twin's (docs/api.md "Measured twins"): the latest measured roll
// and heading, the estimate's standard deviations, the controller's advice, the NIS; null when
// a frame has none (a simulated twin's frames carry null or leave them out).
export const FIELDS = ['t_s', 'phi_deg', 'phi_shadow_deg', 'psi_deg', 'psi_d_deg', 'delta_deg',
  'delta_cmd_deg', 'fin_force_n', 'fin_force_cmd_n', 'eta', 'p_deg_s',
  'phi_meas_deg', 'psi_meas_deg', 'sd_phi_deg', 'sd_psi_deg', 'advised_delta_deg', 'advised_fin_force_n', 'nis'];

export class TelemetryBuffer {
  constructor() { this.clear(); }

  clear() {
    this.seq = [];
    this.cols = {};
    for (const f of FIELDS) this.cols[f] = [];
    this.version = (this.version || 0) + 1;   // bumps when the record restarts
  }

  get length() { return this.seq.length; }
  get lastSeq() { return this.seq.length ? this.seq[this.seq.length - 1] : null; }
  get firstSeq() { return this.seq.length ? this.seq[0] : null; }
  get lastT() { const t = this.cols.t_s; return t.length ? t[t.length - 1] : null; }

  // Appends one live frame. Returns false for a duplicate or an older frame (merge() takes those).
  push(frame) {
    if (!isFrame(frame)) return false;
    const n = this.seq.length;
    if (n && frame.seq <= this.seq[n - 1]) return false;
    if (n && frame.t_s < this.cols.t_s[n - 1]) this.clear();   // the twin was reset
    this.seq.push(frame.seq);
    for (const f of FIELDS) this.cols[f].push(num(frame[f]));
    return true;
  }

  // Merges frames in any order (history back-fill, a replay). Keeps only the frames after the
  // last reset found in the merged record.
  merge(frames) {
    const good = frames.filter(isFrame);
    if (!good.length) return 0;
    const bySeq = new Map();
    for (let i = 0; i < this.seq.length; i++) bySeq.set(this.seq[i], i);
    const rows = [];
    for (let i = 0; i < this.seq.length; i++) rows.push({ seq: this.seq[i], own: i });
    let added = 0;
    for (const fr of good) {
      if (bySeq.has(fr.seq)) continue;
      bySeq.set(fr.seq, -1);
      rows.push({ seq: fr.seq, frame: fr });
      added++;
    }
    if (!added) return 0;
    rows.sort((a, b) => a.seq - b.seq);
    const t = r => (r.frame ? num(r.frame.t_s) : this.cols.t_s[r.own]);
    let start = 0;
    for (let i = 1; i < rows.length; i++) if (t(rows[i]) < t(rows[i - 1])) start = i;
    const cols = {};
    for (const f of FIELDS) cols[f] = [];
    const seq = [];
    for (let i = start; i < rows.length; i++) {
      const r = rows[i];
      seq.push(r.seq);
      for (const f of FIELDS) cols[f].push(r.frame ? num(r.frame[f]) : this.cols[f][r.own]);
    }
    this.seq = seq;
    this.cols = cols;
    return added;
  }

  // Drops frames older than windowS before the newest one; splices in chunks (cheap amortised).
  trim(windowS) {
    const t = this.cols.t_s;
    const n = t.length;
    if (!n) return;
    const from = t[n - 1] - windowS * 1.02;
    if (t[0] >= from) return;
    let lo = 0, hi = n - 1;
    while (lo < hi) { const mid = (lo + hi) >> 1; if (t[mid] < from) lo = mid + 1; else hi = mid; }
    if (lo < 64 && lo < n / 8) return;
    this.seq.splice(0, lo);
    for (const f of FIELDS) this.cols[f].splice(0, lo);
  }
}

function isFrame(f) {
  return f && typeof f === 'object' && Number.isFinite(f.seq) && Number.isFinite(f.t_s);
}
function num(v) { return typeof v === 'number' && Number.isFinite(v) ? v : null; }
