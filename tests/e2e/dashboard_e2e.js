#!/usr/bin/env node
// End-to-end test of the dashboard (web_static/) in headless Chromium against a real
// shiptwin-server started here on a free loopback port. Through the UI only, it:
//   0. checks the forms are the server's: the gain inputs, the custom-twin form, the heading and
//      sea inputs carry exactly the fields and ranges of the served OpenAPI document's
//      TwinConfig, the sea-state lists the presets of GET /sea-states, and a gain at its
//      exclusive minimum is refused on the page;
//   1. creates a twin from a preset (SS5, 90° beam seas, VSC) at --time-scale (default 20);
//   2. checks the roll chart holds the server's frames: every (t_s, φ, φ_shadow) point the chart
//      shows within the server's history equals the server's GET /telemetry frame at that t_s;
//   3. sets the heading through the number field and sees the ψd series, which the page takes
//      from the server's telemetry, move to the new setpoint, frame for frame equal to the
//      server's psi_d_deg (the test never lets the page see the value it typed except via
//      the server);
//   3b. switches the sea to waves fixed in space (follows_heading) and turns the ship: the wave
//      arrow stays on the wave direction β the server reports and the read-out's encounter
//      angle χ is β − ψ for the ψ it shows, all through the turn;
//   4. once the windowed RSR(φ) of the VSC is established, switches the controller off with
//      the mode button and sees the windowed RSR read-out fall (checked against the server's
//      metrics);
//   4b. asks "What if…?" for the shortest horizon: the page sends an ensemble of 20 and shows,
//      for every metric row, the mean and the 10-90 % band of the server's answer;
//   5. saves a screenshot;
//   6. creates a twin with the custom form (a field of each configuration object, inside its
//      range and off its default; fields the document marks for measured twins only are hidden
//      until the form's source is "measured") and finds the values in its configuration;
//   7. watches the preset twin again (its measured-twin series hidden), presses Follow
//      (measured): a measured twin with feed_from = the preset twin is created and watched, its
//      tracking status appears coloured with the NIS and its dof, the roll and heading charts
//      show the measured values (equal to the server's phi_meas_deg / psi_meas_deg) over the
//      estimate with its ±2 sd band, and the rudder and fin charts the advice; a second
//      screenshot;
//   8. the roll polar of the preset twin: the form carries PolarRequest's ranges, defaults,
//      criteria and controllers; a polar with the form's defaults is started and cancelled (the server says
//      cancelled); then a small one (4 courses × 2 speeds, 60 s, 1 seed, roll RMS ≤ 1°) runs to done, its
//      progress carried by the stream's job messages; the plot holds exactly the numbers of the
//      server's GET /jobs/{id} (every cell's roll RMS mean, the recommended cell), the progress
//      bar reached 100 %, the canvas shows each cell in its colour, hovering a cell shows its
//      numbers and a click runs a forecast whose request carries its course and speed; a third
//      screenshot (polar.png); watched again (after another twin, and in the page reloaded) the
//      twin shows that polar, and with the stream's job messages withheld from the page a polar
//      is followed to done by GET alone;
//   9. the estimated sea: a twin from the SS5 45° preset (following quartering seas, so one
//      encounter frequency has several wave frequencies) and, by Follow, a measured twin fed by
//      it; once its view's estimate.sea is non-null the panel "Sea (estimated)" shows the
//      server's Hs and T1 with ± 2 sd beside the configured ones, every branch with the chosen
//      one marked and the rule named, and "not observable" on the rudder gain when the server
//      says so; "What if…?" on the measured twin shows the ensemble band; a fourth screenshot.
//      It fails on any browser console error or page exception.
// Exit codes: 0 pass, 1 fail, 77 skip (only when no Chromium executable exists).
//
// usage: node dashboard_e2e.js --server BIN [--static-dir DIR] [--screenshot PNG] [--time-scale X]

'use strict';
const { spawn } = require('child_process');
const fs = require('fs');
const path = require('path');

const SKIP = 77;
const TOTAL_TIMEOUT_MS = 240000;
const CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

function args() {
  const a = process.argv.slice(2), o = {};
  for (let i = 0; i < a.length; i++) {
    if (!a[i].startsWith('--')) continue;
    o[a[i].slice(2)] = a[i + 1];
    i++;
  }
  const root = path.resolve(__dirname, '..', '..');
  return {
    server: o.server,
    staticDir: o['static-dir'] || path.join(root, 'web_static'),
    screenshot: o.screenshot || path.join(process.cwd(), 'dashboard-e2e.png'),
    timeScale: Number(o['time-scale'] || 20),
  };
}

function findChromium() {
  const candidates = [process.env.SHIPTWIN_CHROMIUM, '/usr/bin/chromium', '/usr/bin/chromium-browser'];
  for (const dir of (process.env.PATH || '').split(':')) {
    if (dir) candidates.push(path.join(dir, 'chromium'), path.join(dir, 'chromium-browser'));
  }
  return candidates.find(p => {
    if (!p) return false;
    try { fs.accessSync(p, fs.constants.X_OK); return fs.statSync(p).isFile(); } catch { return false; }
  }) || null;
}

const log = (...m) => console.log(`[e2e ${((Date.now() - T0) / 1000).toFixed(1)}s]`, ...m);
const T0 = Date.now();
const sleep = ms => new Promise(r => setTimeout(r, ms));

// Polls fn() until it returns a truthy value; throws with `what` after timeoutMs.
async function until(what, fn, timeoutMs, everyMs = 200) {
  const end = Date.now() + timeoutMs;
  let last;
  while (Date.now() < end) {
    last = await fn();
    if (last) return last;
    await sleep(everyMs);
  }
  throw new Error(`timed out after ${timeoutMs / 1000} s waiting for ${what}`);
}

function startServer(bin, staticDir) {
  return new Promise((resolve, reject) => {
    const proc = spawn(bin, ['--host', '127.0.0.1', '--port', '0', '--no-demo', '--static-dir', staticDir],
      { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    const timer = setTimeout(() => reject(new Error(`server did not print its address in 20 s:\n${out}\n${err}`)), 20000);
    proc.stdout.on('data', d => {
      out += d;
      const m = /listening (http:\/\/[0-9.]+:\d+)/.exec(out);
      if (m) { clearTimeout(timer); resolve({ proc, base: m[1], output: () => out + err }); }
    });
    proc.stderr.on('data', d => { err += d; });
    proc.on('exit', code => { clearTimeout(timer); reject(new Error(`server exited (${code}) before listening:\n${out}\n${err}`)); });
    proc.on('error', e => { clearTimeout(timer); reject(e); });
  });
}

async function getJson(url) {
  const r = await fetch(url, { headers: { Accept: 'application/json' } });
  if (!r.ok) throw new Error(`GET ${url}: ${r.status}`);
  return r.json();
}
const itemsOf = d => d.items;
const wrap180 = d => { const w = ((d % 360) + 360) % 360; return w > 180 ? w - 360 : w; };
const wrap360 = d => ((d % 360) + 360) % 360;

// The leaves of an object schema of the served document, {pointer: schema} ($refs followed,
// objects walked into, arrays left out: a form has no control for them). Written here, not
// taken from the page, so the test checks the page against the document itself.
function leaves(doc, schema, prefix = '', out = {}) {
  const deref = x => { while (x && x.$ref) x = x.$ref.slice(2).split('/').reduce((o, k) => o[k], doc); return x; };
  for (const [k, v] of Object.entries(deref(schema).properties || {})) {
    const c = deref(v);
    if (c.type === 'object' || c.properties) leaves(doc, c, `${prefix}/${k}`, out);
    else if (c.type !== 'array') out[`${prefix}/${k}`] = c;
  }
  return out;
}
const bound = v => (Number.isFinite(v) ? String(v) : null);

// The twin sources a TwinConfig field is marked for (the description's "Only on a measured
// twin" or "… twins only." sentence, or the extension `x-shiptwin-source`, on the field or an
// object it is in), or null.
function sourcesAt(doc, pointer) {
  const deref = x => { while (x && x.$ref) x = x.$ref.slice(2).split('/').reduce((o, k) => o[k], doc); return x; };
  const mark = x => {
    const v = x && x['x-shiptwin-source'];
    if (typeof v === 'string') return [v];
    if (Array.isArray(v) && v.length) return v;
    const d = (x && x.description) || '';
    const m = /(?:^|\s)Only on an? (\w+) twin(?=[\s.(]|$)/.exec(d) || /(?:^|\s)(\w+) twins only\.(?=\s|$)/.exec(d);
    return m ? [m[1].toLowerCase()] : null;
  };
  let node = deref(doc.components.schemas.TwinConfig), found = null;
  for (const k of pointer.split('/').slice(1)) {
    node = deref(node && node.properties && node.properties[k]);
    found = mark(node) || found;
  }
  return found;
}

// Step 0: the page's forms against the document and the presets.
async function checkFormsAgainstTheDocument(page, api) {
  const doc = await getJson(`${api}/openapi.json`);
  const seas = (await getJson(`${api}/sea-states`)).items;
  const config = leaves(doc, doc.components.schemas.TwinConfig);
  const controls = await page.evaluate(() => [...document.querySelectorAll('[data-pointer]')].map(el => ({
    id: el.id, pointer: el.dataset.pointer, tag: el.tagName, type: el.type || null,
    min: el.getAttribute('min'), max: el.getAttribute('max'), title: el.title,
    options: el.tagName === 'SELECT' ? [...el.options].map(o => o.value) : null,
    where: el.closest('#gains') ? 'gains' : el.closest('#custom-fields') ? 'custom' : 'other',
  })));
  const problems = [];
  const expectRange = (c, s) => {
    if (c.min !== bound(s.minimum) || c.max !== bound(s.maximum)) {
      problems.push(`${c.id} (${c.pointer}): min ${c.min} max ${c.max}, the document says ${s.minimum} / ${s.maximum}`);
    }
  };
  // the gains: one input per field of every object under /controller, with its range
  const gainPointers = Object.keys(config).filter(p => /^\/controller\/[^/]+\/[^/]+$/.test(p));
  const gains = controls.filter(c => c.where === 'gains');
  if (gains.map(c => c.pointer).sort().join() !== gainPointers.sort().join()) {
    problems.push(`gain inputs ${gains.map(c => c.pointer)} but the document's controller gains are ${gainPointers}`);
  }
  for (const c of gains) expectRange(c, config[c.pointer]);
  for (const c of gains) if (!c.title.includes(config[c.pointer].description)) problems.push(`${c.id}: title is not the document's description`);
  // the custom twin form: a control for every field of TwinConfig
  const custom = controls.filter(c => c.where === 'custom');
  const want = Object.keys(config).sort(), got = custom.map(c => c.pointer).sort();
  if (want.join() !== got.join()) problems.push(`custom form fields ${got} but TwinConfig has ${want}`);
  for (const c of custom) {
    const s = config[c.pointer];
    if (c.tag === 'INPUT' && c.type === 'number') expectRange(c, s);
    if (Array.isArray(s.enum) && c.options.slice(1).join() !== s.enum.join()) problems.push(`${c.id}: options ${c.options}, enum ${s.enum}`);
  }
  // the runtime controls
  for (const [id, pointer] of [['heading-num', '/heading/setpoint_deg'], ['heading-range', '/heading/setpoint_deg'],
    ['sea-hs', '/sea/hs_m'], ['sea-t1', '/sea/t1_s'], ['enc-num', '/sea/encounter_angle_deg'], ['ts-num', '/time_scale']]) {
    const c = controls.find(x => x.id === id);
    if (!c || c.pointer !== pointer) problems.push(`#${id} is not the control of ${pointer}`);
    else expectRange(c, config[pointer]);
  }
  const modes = controls.find(c => c.id === 'enc-mode');
  if (!modes || modes.options.join() !== config['/sea/encounter_mode'].enum.join()) problems.push(`#enc-mode options ${modes && modes.options}, the document's ${config['/sea/encounter_mode'].enum}`);
  const buttons = await page.$$eval('#mode-seg button', bs => bs.map(b => b.dataset.mode));
  if (buttons.join() !== config['/controller/mode'].enum.join()) problems.push(`mode buttons ${buttons}`);
  // the presets
  const seaOptions = await page.$$eval('#sea-select option', os => os.map(o => [o.value, o.textContent]));
  const wantSeas = seas.map(p => String(p.sea_state)).concat(['custom']);
  if (seaOptions.map(o => o[0]).join() !== wantSeas.join()) problems.push(`#sea-select options ${seaOptions.map(o => o[0])}, the server's presets ${wantSeas}`);
  for (const p of seas.filter(x => x.hs_m > 0)) {
    const o = seaOptions.find(x => x[0] === String(p.sea_state));
    if (!o || !o[1].includes(`Hs ${p.hs_m} m`) || !o[1].includes(`T1 ${p.t1_s} s`)) problems.push(`sea state ${p.sea_state} shown as ${o && o[1]}`);
  }
  const ss5 = seas.find(x => x.sea_state === 5);
  const title = await page.getAttribute('button[data-preset="ss5-90"]', 'title');
  if (!title.includes(`Hs ${ss5.hs_m} m, T1 ${ss5.t1_s} s`)) problems.push(`preset button title "${title}"`);
  if (problems.length) throw new Error(`the forms are not the document's:\n  ${problems.join('\n  ')}`);
  return { doc, config, gains: gains.length, custom: custom.length, seas: seas.length };
}

// Step 7: watch `id` again, press Follow, and check the measured twin's view.
async function followWithMeasuredTwin(page, api, id, forms, opt) {
  if (!forms.config['/feed_from'] || !forms.config['/source'] || !forms.config['/source'].enum.includes('measured')) {
    throw new Error('the document has no /feed_from or no source "measured": the server has no measured twins');
  }
  await page.click(`#fleet-body tr[data-twin="${id}"]`);
  await until(`${id} to be watched again`, () => page.evaluate(w => window.shiptwin.watchedId() === w, id), 10000);
  const simSeries = await page.evaluate(() => window.shiptwin.chartSeries('roll'));
  const shownOnSim = simSeries.filter(s => s.show).map(s => s.label);
  if (shownOnSim.some(l => /measured|sd/.test(l))) throw new Error(`a simulated twin's roll chart shows ${shownOnSim}`);
  if (!(await page.evaluate(() => document.getElementById('measured-panel').classList.contains('hidden')))) throw new Error('the estimator panel is shown for a simulated twin');
  if (!(await page.evaluate(() => document.getElementById('sea-panel').classList.contains('hidden')))) throw new Error('the estimated sea panel is shown for a simulated twin');
  await until('the Follow button', async () => page.isEnabled('#b-follow'), 5000);
  await page.click('#b-follow');
  const mid = await until('the measured twin to be watched', () => page.evaluate(w => { const x = window.shiptwin.watchedId(); return x && x !== w ? x : null; }, id), 10000);
  const view = await getJson(`${api}/twins/${mid}`);
  if (view.config.source !== 'measured' || view.config.feed_from !== id) throw new Error(`the new twin ${mid} is not a measured twin following ${id}: ${JSON.stringify({ source: view.config.source, feed_from: view.config.feed_from })}`);
  log(`follow: ${mid} ("${view.name}") is a measured twin with feed_from ${id}`);

  // the tracking status, coloured, and the NIS with its dof
  const frameSchema = forms.doc.components.schemas.TelemetryFrame;
  const trackingEnum = frameSchema && frameSchema.properties && frameSchema.properties.tracking && frameSchema.properties.tracking.enum;
  if (!Array.isArray(trackingEnum)) throw new Error('the document\'s TelemetryFrame has no tracking enum');
  const seen = new Set();
  const badge = await until('the tracking status', async () => {
    const b = await page.evaluate(() => {
      const el = document.getElementById('m-tracking');
      return { text: el.textContent, cls: el.className, panel: !document.getElementById('measured-panel').classList.contains('hidden'), nis: document.getElementById('m-nis').textContent };
    });
    if (b.panel && trackingEnum.includes(b.text)) seen.add(b.text);
    return b.panel && trackingEnum.includes(b.text) && b.text !== 'none' && b.cls.includes(`tracking-${b.text}`) && /^\d+\.\d\d \(\d+ dof\)$/.test(b.nis) ? b : null;
  }, 20000, 150);
  // the badge can show within a few frames of the twin's start: wait for 20 frames to compare
  const frames = await until('20 telemetry frames of the measured twin', async () => {
    const f = itemsOf(await getJson(`${api}/twins/${mid}/telemetry?last_s=600`));
    return f.length >= 20 ? f : null;
  }, 10000, 100);
  const serverStatuses = new Set(frames.map(f => f.tracking));
  if (!serverStatuses.has(badge.text)) throw new Error(`the page says ${badge.text}, the server's frames say ${[...serverStatuses]}`);
  log(`tracking: "${badge.text}" (class ${badge.cls.trim()}), NIS ${badge.nis}; the server's frames had ${[...serverStatuses].join(', ')}`);

  // the overlay: measured roll and heading over the estimate, the ±2 sd band, the advice
  const series = await page.evaluate(() => ['roll', 'yaw', 'rudder', 'fin'].map(n => window.shiptwin.chartSeries(n)));
  const want = [['roll', ['φ measured', 'φ + 2 sd', 'φ − 2 sd']], ['yaw', ['ψ measured', 'ψ + 2 sd', 'ψ − 2 sd']], ['rudder', ['δ advised']], ['fin', ['advised']]];
  want.forEach(([chart, labels], k) => {
    for (const l of labels) {
      const s = series[k].find(x => x.label === l);
      if (!s || !s.show) throw new Error(`the ${chart} chart of a measured twin does not show "${l}": ${JSON.stringify(series[k])}`);
    }
  });
  await until('20 measured roll points', async () => (await page.evaluate(() => window.shiptwin.chartData('roll')))[3].filter(v => v !== null).length >= 20, 15000);
  const roll = await page.evaluate(() => window.shiptwin.chartData('roll'));
  const yaw = await page.evaluate(() => window.shiptwin.chartData('yaw'));
  const byT = new Map(itemsOf(await getJson(`${api}/twins/${mid}/telemetry?last_s=600`)).map(f => [f.t_s, f]));
  let checked = 0, banded = 0;
  for (let i = 0; i < roll[0].length; i++) {
    const f = byT.get(roll[0][i]);
    if (!f) continue;
    if (f.phi_deg !== roll[1][i] || (f.phi_meas_deg ?? null) !== roll[3][i]) throw new Error(`roll chart at t=${roll[0][i]}: estimate ${roll[1][i]}, measured ${roll[3][i]}; the server's frame ${f.phi_deg}, ${f.phi_meas_deg}`);
    if (Number.isFinite(f.sd_phi_deg) && f.sd_phi_deg > 0) {
      if (Math.abs(roll[4][i] - (f.phi_deg + 2 * f.sd_phi_deg)) > 1e-9 || Math.abs(roll[5][i] - (f.phi_deg - 2 * f.sd_phi_deg)) > 1e-9) {
        throw new Error(`roll band at t=${roll[0][i]}: [${roll[5][i]}, ${roll[4][i]}], the server's φ ${f.phi_deg} ± 2·${f.sd_phi_deg}`);
      }
      banded++;
    }
    checked++;
  }
  if (checked < 15 || banded < 15) throw new Error(`only ${checked} measured roll points (${banded} with a band) found in the server's telemetry`);
  const yawMeas = yaw[3].filter(v => v !== null).length, yawBand = yaw[4].filter(v => v !== null).length;
  if (yawMeas < 15 || yawBand < 15) throw new Error(`heading chart: ${yawMeas} measured points, ${yawBand} band points`);
  const rudder = await page.evaluate(() => window.shiptwin.chartData('rudder'));
  if (rudder[5].filter(v => v !== null).length < 15) throw new Error('the rudder chart has no advice');
  const rms = a => Math.sqrt(a.reduce((x, v) => x + v * v, 0) / a.length);
  const diffs = roll[1].map((v, i) => (v !== null && roll[3][i] !== null ? v - roll[3][i] : null)).filter(v => v !== null);
  log(`overlay: ${checked} roll points equal to the server's (estimate, measured), ${banded} with the ±2 sd band; ${yawMeas} measured heading points; RMS(estimate − measured) roll ${rms(diffs).toFixed(3)}°; advice on the rudder chart`);

  // the screenshot with the 60 s window, which the measured twin's short record fills
  await page.click('#window-seg button[data-window="60"]');
  await sleep(1500);
  const shot = opt.screenshot.replace(/(\.png)?$/, '-measured.png');
  await page.screenshot({ path: shot, fullPage: true });
  log(`screenshot: ${shot}`);
}

// Step 8: the roll polar of twin `id`, run from the dashboard.
async function runPolar(page, api, id, forms, opt) {
  const doc = forms.doc;
  const deref = x => { while (x && x.$ref) x = x.$ref.slice(2).split('/').reduce((o, k) => o[k], doc); return x; };
  if (!doc.paths['/api/v1/twins/{id}/polar'] || !doc.components.schemas.PolarRequest) throw new Error('the served document has no polar route or PolarRequest schema');
  const req = deref(doc.components.schemas.PolarRequest).properties;
  const P = k => deref(req[k]);
  const crit = deref(P('criteria').properties.roll_rms_deg);
  // the job messages the page's stream receives (the socket opens when the twin is watched)
  const jobFrames = [];
  page.on('websocket', ws => ws.on('framereceived', f => {
    if (typeof f.payload !== 'string' || !f.payload.includes('"job"')) return;
    try { const m = JSON.parse(f.payload); if (m.type === 'job') jobFrames.push(m); } catch { /* a binary or partial frame */ }
  }));
  await page.click(`#fleet-body tr[data-twin="${id}"]`);
  await until(`${id} to be watched again`, () => page.evaluate(w => window.shiptwin.watchedId() === w && window.shiptwin.polar().twin === w, id), 10000);
  await until('the polar Start button', () => page.isEnabled('#polar-start'), 5000);

  // the form is the document's
  const problems = [];
  const attr = (sel, a) => page.getAttribute(sel, a);
  for (const [sel, sch] of [['#polar-step', P('heading_step_deg')], ['#polar-horizon', P('horizon_s')], ['#polar-seeds', P('seeds')], ['#polar-roll-rms', crit]]) {
    const [min, max, ph] = [await attr(sel, 'min'), await attr(sel, 'max'), await attr(sel, 'placeholder')];
    if (min !== bound(sch.minimum) || max !== bound(sch.maximum)) problems.push(`${sel}: min ${min} max ${max}, the document says ${sch.minimum} / ${sch.maximum}`);
    if (sch.default !== undefined && ph !== String(sch.default)) problems.push(`${sel}: placeholder ${ph}, the document's default ${sch.default}`);
  }
  const ctl = await page.$$eval('#polar-controller option', os => os.map(o => o.value));
  if (ctl.join() !== P('controller').enum.join()) problems.push(`controllers ${ctl}, the document's ${P('controller').enum}`);
  if (ctl.includes('off')) problems.push('the controller list offers off, which cannot hold a course');
  // no default roll limit in the document: the page starts with a value inside its range (the
  // user's choice, docs/dashboard.md); with one, the empty input shows it
  const rollStart = await page.inputValue('#polar-roll-rms');
  if (crit.default === undefined && !(Number(rollStart) > crit.minimum && Number(rollStart) <= crit.maximum)) problems.push(`#polar-roll-rms starts at "${rollStart}"`);
  const others = Object.keys(deref(P('criteria')).properties).filter(k => k !== 'roll_rms_deg');
  for (const k of others) if (!(await page.$(`#polar-criteria [data-pointer="/criteria/${k}"]`))) problems.push(`no input for /criteria/${k}`);
  const speedsPh = await attr('#polar-speeds', 'placeholder');
  if (Array.isArray(P('speeds_mps').default) && speedsPh !== P('speeds_mps').default.join(', ')) problems.push(`#polar-speeds placeholder ${speedsPh}`);
  if (problems.length) throw new Error(`the polar form is not the document's:\n  ${problems.join('\n  ')}`);
  log(`polar form: ranges and defaults of PolarRequest (roll RMS limit ${crit.default !== undefined ? `default ${crit.default}` : `no default, the form starts at ${rollStart}`}°, other limits ${others.join(', ')}), controllers ${ctl.join(', ')}`);

  // a polar of the defaults (hundreds of cells), cancelled
  const posted = () => page.waitForRequest(r => /\/polar$/.test(r.url()) && r.method() === 'POST', { timeout: 10000 });
  let post = posted();
  await page.click('#polar-start');
  const bigBody = (await post).postDataJSON();
  if (Object.keys(bigBody).some(k => k !== 'controller' && k !== 'criteria') || JSON.stringify(bigBody.criteria) !== JSON.stringify({ roll_rms_deg: Number(rollStart) })) throw new Error(`an untouched form sent ${JSON.stringify(bigBody)}`);
  const big = await until('the first job to be shown', () => page.evaluate(() => window.shiptwin.polar().job), 10000, 100);
  await until('Cancel to be enabled', () => page.isEnabled('#polar-cancel'), 5000, 100);
  await page.click('#polar-cancel');
  await until(`job ${big.id} cancelled on the server and on the page`, async () => {
    const v = await getJson(`${api}/jobs/${big.id}`);
    const snap = await page.evaluate(() => window.shiptwin.polar());
    return v.status === 'cancelled' && snap.job.status === 'cancelled' && snap.bar.text.includes('cancelled') ? v : null;
  }, 15000);
  log(`polar: a default polar (${big.progress ? big.progress.cells_total : '?'} cells) started and cancelled from the page`);

  // a small polar, run to the end
  const courses = [0, 90, 180, 270], speeds = [4, 8];
  await page.fill('#polar-headings', courses.join(', '));
  if (!(await page.isDisabled('#polar-step'))) throw new Error('a list of courses left the course step enabled');
  await page.fill('#polar-speeds', speeds.join(' '));
  await page.fill('#polar-horizon', '60');
  await page.fill('#polar-seeds', '1');
  await page.selectOption('#polar-controller', 'vsc');
  // a strict roll limit, so that beam-sea cells of this SS5 twin break it (the hatching and the
  // boundary are drawn) while head and following seas keep it
  const limit = 1;
  await page.fill('#polar-roll-rms', String(limit));
  post = posted();
  await page.click('#polar-start');
  const body = (await post).postDataJSON();
  const want = { headings_deg: courses, speeds_mps: speeds, horizon_s: 60, seeds: 1, criteria: { roll_rms_deg: limit }, controller: 'vsc' };
  if (JSON.stringify(body) !== JSON.stringify(want)) throw new Error(`the page sent ${JSON.stringify(body)}, expected ${JSON.stringify(want)}`);
  const job = await until('the job to be shown', () => page.evaluate(b => { const j = window.shiptwin.polar().job; return j && j.id !== b ? j : null; }, big.id), 10000, 50);
  const bars = [];
  const snap = await until(`job ${job.id} to be done and drawn`, async () => {
    const x = await page.evaluate(() => window.shiptwin.polar());
    if (x.bar.value !== null) bars.push(x.bar.value);
    return x.job && x.job.status === 'done' && x.drawn && x.drawn.job === job.id ? x : null;
  }, 90000, 100);
  const view = await getJson(`${api}/jobs/${job.id}`);
  if (view.status !== 'done' || !view.result) throw new Error(`GET /jobs/${job.id}: ${view.status}`);
  const res = view.result;
  // the plot holds exactly the server's numbers
  const drawn = snap.drawn;
  if (drawn.cells.length !== res.cells.length || res.cells.length !== courses.length * speeds.length) throw new Error(`${drawn.cells.length} cells drawn, the server's result has ${res.cells.length}`);
  res.cells.forEach((c, k) => {
    const d = drawn.cells[k];
    if (d.index !== k || d.course_deg !== c.course_deg || d.speed_mps !== c.speed_mps || d.roll_rms_mean !== c.roll_rms_deg.mean || d.feasible !== c.feasible) {
      throw new Error(`cell ${k}: drawn ${JSON.stringify(d)}, the server's ${JSON.stringify({ course_deg: c.course_deg, speed_mps: c.speed_mps, roll_rms_mean: c.roll_rms_deg.mean, feasible: c.feasible })}`);
    }
  });
  if (JSON.stringify(drawn.recommended) !== JSON.stringify(res.recommended)) throw new Error(`recommended drawn ${JSON.stringify(drawn.recommended)}, the server's ${JSON.stringify(res.recommended)}`);
  if (drawn.wave_direction_deg !== res.wave_direction_deg || JSON.stringify(drawn.current) !== JSON.stringify(res.current)) throw new Error('the wave direction or the current course drawn is not the server\'s');
  if (res.recommended && (!drawn.recommendedAt || !Number.isFinite(drawn.recommendedAt.x))) throw new Error('no recommended marker drawn');
  // the progress bar reached 100 % with the server's count, from the stream's job messages
  const mine = jobFrames.filter(m => m.job === job.id);
  if (snap.bar.value !== 1 || !snap.bar.text.includes(`${res.cells.length} / ${res.cells.length} cells`) || view.progress.cells_done !== view.progress.cells_total) {
    throw new Error(`the progress bar ended at ${snap.bar.value} ("${snap.bar.text}"), the server's progress ${JSON.stringify(view.progress)}`);
  }
  if (!mine.length || mine[mine.length - 1].status !== 'done') throw new Error(`the page's stream carried ${mine.length} job messages for ${job.id} (last ${mine.length ? mine[mine.length - 1].status : '-'})`);
  // the canvas: each cell meeting the criteria in its colour at its probe point, and more than one colour
  const px = await page.evaluate(() => {
    const c = document.getElementById('polar-canvas');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const at = (x, y) => { const i = (Math.round(y) * c.width + Math.round(x)) * 4; return [d[i], d[i + 1], d[i + 2], d[i + 3]]; };
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] === 255) colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    const s = window.shiptwin.polar().drawn;
    return { colours: colours.size, probes: s.cells.map(k => at(k.probe.x * s.dpr, k.probe.y * s.dpr)), dataset: c.dataset.job };
  });
  if (px.colours < 2) throw new Error(`the polar canvas has ${px.colours} colour(s)`);
  if (px.dataset !== job.id) throw new Error(`the canvas says job ${px.dataset}`);
  let probed = 0;
  drawn.cells.forEach((d, k) => {
    const cur = drawn.currentAt;
    if (!d.feasible || (cur && Math.hypot(cur.x - d.probe.x, cur.y - d.probe.y) < 14)) return;
    const p = px.probes[k];
    if (p[3] !== 255 || d.rgb.some((v, j) => Math.abs(v - p[j]) > 2)) throw new Error(`cell ${k} (${d.course_deg}°, ${d.speed_mps} m/s, roll RMS ${d.roll_rms_mean}°) is drawn rgba(${p}), its colour is rgb(${d.rgb})`);
    probed++;
  });
  const distinct = new Set(drawn.cells.map(d => d.rgb.join())).size;
  log(`polar: job ${job.id} done (${view.progress.simulated_s} s simulated); the plot holds the server's ${res.cells.length} cells (roll RMS ${res.cells.map(c => c.roll_rms_deg.mean.toFixed(2)).join(', ')}°; ${res.cells.filter(c => c.feasible).length} meet the criteria) and its recommended ${JSON.stringify(res.recommended)}; ${mine.length} job messages on the stream, the bar went through ${new Set(bars).size} values to 100 %; ${px.colours} colours on the canvas, ${probed} cells checked at their pixels, ${distinct} distinct cell colours`);
  if (!probed) throw new Error('no cell that meets the criteria could be checked at its pixel');

  // hover a cell: its numbers; click it: a forecast of its course and speed
  const k = drawn.cells.findIndex(d => d.course_deg === 90 && d.speed_mps === 8);
  const target = drawn.cells[k], cell = res.cells[k];
  const box = await page.locator('#polar-canvas').boundingBox();
  await page.mouse.move(box.x + target.probe.x, box.y + target.probe.y);
  const text = await until('the hovered cell\'s numbers', async () => {
    const t = await page.textContent('#polar-cell');
    return t.includes('Cell:') && t.includes('course 90° · 8 m/s') ? t : null;
  }, 5000, 100);
  for (const want2 of [`roll RMS ${cell.roll_rms_deg.mean.toFixed(2)}`, `max ${cell.roll_max_deg.mean.toFixed(2)}°`, `encounter angle χ ${Math.round(cell.encounter_angle_deg)}°`]) {
    if (!text.includes(want2)) throw new Error(`hover text "${text}" lacks "${want2}"`);
  }
  const fcReq = page.waitForRequest(r => /\/forecast$/.test(r.url()) && r.method() === 'POST', { timeout: 10000 });
  await page.mouse.click(box.x + target.probe.x, box.y + target.probe.y);
  const fc = (await fcReq).postDataJSON();
  const sp = fc.changes && fc.changes.heading && fc.changes.heading.setpoint_deg;
  if (!Number.isFinite(sp) || wrap360(sp) !== cell.course_deg || fc.changes.speed_mps !== cell.speed_mps) throw new Error(`a click on the ${cell.course_deg}° ${cell.speed_mps} m/s cell sent the forecast ${JSON.stringify(fc)}`);
  await until('the forecast of that course', async () => {
    const shown = await page.evaluate(() => !document.getElementById('fc-table').classList.contains('hidden') && document.getElementById('fc-col').textContent);
    return shown && shown.includes('course 90°') ? shown : null;
  }, 20000, 100);
  log(`polar: hover shows "${text.slice(0, 80)}…"; a click ran the forecast ${JSON.stringify(fc.changes)}`);
  await page.mouse.move(box.x + target.probe.x, box.y + target.probe.y);
  const shot = path.join(path.dirname(opt.screenshot), 'polar.png');
  await page.locator('#polar').screenshot({ path: shot });
  log(`screenshot: ${shot}`);

  // watched again, the twin shows its last polar (GET /jobs): after another twin, and in a page
  // loaded anew whose stream has the job messages withheld; a polar started there is followed
  // by GET /jobs/{id} alone
  await page.click('#fleet-body tr[data-twin="e2e-custom"]');
  await until('e2e-custom to be watched', () => page.evaluate(() => window.shiptwin.watchedId() === 'e2e-custom' && window.shiptwin.polar().twin === 'e2e-custom'), 10000);
  if ((await page.evaluate(() => window.shiptwin.polar())).drawn) throw new Error('the polar of another twin is shown for e2e-custom');
  await page.click(`#fleet-body tr[data-twin="${id}"]`);
  await until(`${id}'s last polar ${job.id} to be shown again`, () => page.evaluate(j => { const x = window.shiptwin.polar(); return x.drawn && x.drawn.job === j; }, job.id), 10000);
  let withheld = 0;
  await page.routeWebSocket(/\/api\/v1\/twins\/[^/]+\/stream/, ws => {
    const server = ws.connectToServer();
    server.onMessage(m => {
      if (typeof m === 'string' && m.includes('"job"') && (() => { try { return JSON.parse(m).type === 'job'; } catch { return false; } })()) withheld++;
      else ws.send(m);
    });
  });
  await page.reload({ waitUntil: 'load', timeout: 15000 });   // the route applies to sockets of a new page
  await until(`${id} watched after the reload, with its last polar ${job.id}`, () => page.evaluate(([w, j]) => {
    const x = window.shiptwin && window.shiptwin.polar && window.shiptwin.polar();
    return x && x.twin === w && x.drawn && x.drawn.job === j;
  }, [id, job.id]), 20000);
  const gets = [];
  page.on('request', r => { if (r.method() === 'GET' && /\/api\/v1\/jobs\/[^/?]+$/.test(r.url())) gets.push(r.url()); });
  await page.fill('#polar-headings', '0, 180');
  await page.fill('#polar-speeds', '6');
  await page.click('#polar-start');
  const quiet = await until('the third job to be shown', () => page.evaluate(j => { const x = window.shiptwin.polar().job; return x && x.id !== j ? x : null; }, job.id), 10000, 50);
  const after = await until(`job ${quiet.id} to be done and drawn without job messages`, async () => {
    const x = await page.evaluate(() => window.shiptwin.polar());
    return x.job.status === 'done' && x.drawn && x.drawn.job === quiet.id ? x : null;
  }, 60000, 100);
  const qv = await getJson(`${api}/jobs/${quiet.id}`);
  if (after.drawn.cells.map(c => c.roll_rms_mean).join() !== qv.result.cells.map(c => c.roll_rms_deg.mean).join()) throw new Error(`job ${quiet.id}: drawn ${after.drawn.cells.map(c => c.roll_rms_mean)}, the server's ${qv.result.cells.map(c => c.roll_rms_deg.mean)}`);
  const polled = gets.filter(u => u.endsWith(`/jobs/${quiet.id}`)).length;
  if (!polled || after.bar.value !== 1) throw new Error(`job ${quiet.id} followed with ${polled} GETs, bar ${after.bar.value}`);
  if (!withheld) throw new Error('no job message was withheld from the page: the fallback was not what followed the job');
  log(`polar: watched again (after another twin, and after a reload) ${id} showed its last polar ${job.id}; with ${withheld} job messages withheld, job ${quiet.id} was followed by ${polled} GET(s) to done, the plot equal to the server's`);
}

// Step 9: the estimated sea of a measured twin that follows a twin in following quartering seas.
async function estimatedSea(page, api, opt) {
  await page.fill('#new-time-scale', String(opt.timeScale));   // the page was reloaded in step 8
  await page.click('button[data-preset="ss5-45"]');
  const before = await page.evaluate(() => window.shiptwin.watchedId());
  const sim = await until('the SS5 45° twin to be watched', async () => {
    const w = await page.evaluate(() => window.shiptwin.watchedId());
    if (!w) return null;
    const v = await getJson(`${api}/twins/${w}`);
    return v.config.source !== 'measured' && v.config.sea.sea_state === 5 && v.config.sea.encounter_angle_deg === 45 ? w : null;
  }, 10000);
  if (!(await page.evaluate(() => document.getElementById('sea-panel').classList.contains('hidden')))) throw new Error('the estimated sea panel is shown for a simulated twin');
  // the twin view answers the page receives (it polls them every second): the panel is checked
  // against what the page was given, not against a later GET of the test's own
  const views = [];
  page.on('response', async r => {
    if (r.request().method() !== 'GET' || !/\/api\/v1\/twins\/[^/?]+$/.test(r.url()) || !r.ok()) return;
    try { views.push(await r.json()); } catch { /* a page navigated away */ }
    if (views.length > 20) views.splice(0, views.length - 20);
  });
  await until('the Follow button', async () => page.isEnabled('#b-follow'), 5000);
  await page.click('#b-follow');
  const mid = await until('the measured twin to be watched', () => page.evaluate(([a, b]) => { const x = window.shiptwin.watchedId(); return x && x !== a && x !== b ? x : null; }, [sim, before]), 10000);
  const first = await getJson(`${api}/twins/${mid}`);
  if (first.config.source !== 'measured' || first.config.feed_from !== sim) throw new Error(`${mid} is not a measured twin fed by ${sim}`);
  if (!first.estimate || !Object.prototype.hasOwnProperty.call(first.estimate, 'sea')) throw new Error(`the measured twin's view has no estimate.sea: ${JSON.stringify(first.estimate).slice(0, 300)}`);
  // estimate.sea non-null, with an Hs and a T1, and in these following seas more than one branch;
  // and a minute of ship time (3 s at time scale 20), so the estimate has moved from its prior
  // and the charts of the screenshot have a record
  let sawNull = false;
  const est = await until('estimate.sea with Hs, T1 and several branches, at t >= 60 s', async () => {
    const v = await getJson(`${api}/twins/${mid}`);
    const sea = v.estimate.sea;
    if (sea === null) sawNull = true;
    return v.t_s >= 60 && sea && Number.isFinite(sea.hs_m) && Number.isFinite(sea.t1_s) && Array.isArray(sea.branches) && sea.branches.length >= 2 ? v : null;
  }, 30000, 250).catch(async e => {
    const v = await getJson(`${api}/twins/${mid}`);
    throw new Error(`${e.message}: the last estimate.sea ${JSON.stringify(v.estimate.sea)}`);
  });
  log(`estimated sea: ${mid} follows ${sim} (SS5 45°)${sawNull ? ', estimate.sea null at first' : ''}; at t=${est.t_s.toFixed(1)} s estimate.sea has Hs ${est.estimate.sea.hs_m.toFixed(2)} m, T1 ${est.estimate.sea.t1_s.toFixed(2)} s, ${est.estimate.sea.branches.length} branches`);

  // what the page must show for a view, written here from the contract (not from js/sea.js)
  const f = (v, d) => v.toFixed(d).replace(/^-(0\.?0*)$/, '$1');
  const pm = (v, sd, d, unit) => (!Number.isFinite(v) ? '—' : Number.isFinite(sd) && sd >= 0 ? `${f(v, d)} ± ${f(2 * sd, d)} ${unit}` : `${f(v, d)} ${unit} ± —`);
  const expected = sea => ({
    hs: pm(sea.hs_m, sea.hs_sd_m, 2, 'm'), t1: pm(sea.t1_s, sea.t1_sd_s, 1, 's'),
    hsPrior: sea.prior && Number.isFinite(sea.prior.hs_m) ? `${f(sea.prior.hs_m, 2)} m` : '—',
    t1Prior: sea.prior && Number.isFinite(sea.prior.t1_s) ? `${f(sea.prior.t1_s, 1)} s` : '—',
    branches: sea.branches.map((b, i) => ({ n: String(i + 1), t1: pm(b.t1_s, b.t1_sd_s, 1, 's'), hs: pm(b.hs_m, b.hs_sd_m, 2, 'm'), chosen: i === sea.branch, overtaking: b.overtaking === true })),
    rule: Number.isInteger(sea.branch) ? `Chosen: ${sea.branch + 1}, by the rule ${sea.branch_rule}` : 'none is chosen',
    count: `${sea.branches.length} branches`,
    rudder: sea.rudder_observable === false,
  });
  const shown = () => page.evaluate(() => {
    const cell = (key, i) => { const tr = document.querySelector(`#sea-body tr[data-key="${key}"]`); return tr ? tr.children[i].textContent : null; };
    return {
      visible: !document.getElementById('sea-panel').classList.contains('hidden') && !document.getElementById('sea-tables').classList.contains('hidden'),
      hs: cell('hs', 1), t1: cell('t1', 1), hsPrior: cell('hs', 2), t1Prior: cell('t1', 2), rudder: cell('kw_rudder', 1),
      omega0: cell('omega0', 1), kwFin: cell('kw_fin', 1),
      roll: [...document.querySelectorAll('#sea-roll-body tr')].map(tr => tr.children[1].textContent),
      summary: document.getElementById('sea-branch-text').textContent,
      table: !document.getElementById('sea-branches').classList.contains('hidden'),
      branches: [...document.querySelectorAll('#sea-branches-body tr')].map(tr => ({ n: tr.children[0].textContent, omega: tr.children[1].textContent, t1: tr.children[2].textContent, hs: tr.children[3].textContent, chosen: tr.classList.contains('chosen'), mark: tr.children[5].textContent })),
      title: document.querySelector('#sea-panel h2').textContent,
    };
  });
  const differences = (x, want) => {
    const d = [];
    if (!x.visible) d.push('the panel is hidden');
    if (x.title !== 'Sea (estimated)') d.push(`the panel's title "${x.title}"`);
    for (const k of ['hs', 't1', 'hsPrior', 't1Prior']) if (x[k] !== want[k]) d.push(`${k} "${x[k]}", expected "${want[k]}"`);
    if (x.table !== (want.branches.length >= 2)) d.push(`the branch table is ${x.table ? 'shown' : 'hidden'} for ${want.branches.length} branch(es)`);
    if (x.branches.length !== want.branches.length) d.push(`${x.branches.length} branch rows, the server's ${want.branches.length}`);
    want.branches.forEach((b, i) => {
      const r = x.branches[i];
      if (!r) return;
      if (r.n !== b.n || r.t1 !== b.t1 || r.hs !== b.hs || r.chosen !== b.chosen || (r.mark === '◀ chosen') !== b.chosen || /, overtaking$/.test(r.omega) !== b.overtaking) d.push(`branch ${i}: ${JSON.stringify(r)}, expected ${JSON.stringify(b)}`);
    });
    if (!x.summary.startsWith(want.count) || !x.summary.includes(want.rule)) d.push(`the sentence "${x.summary}" lacks "${want.count}" or "${want.rule}"`);
    if (want.rudder !== /^not observable/.test(x.rudder || '')) d.push(`the rudder gain "${x.rudder}", rudder_observable ${!want.rudder}`);
    return d;
  };
  let last = null;
  const match = await until('the panel to show the estimated sea of a view the page received', async () => {
    const x = await shown();
    // views with several branches (ω0 may for a while lie above the peak of ω_e(ω), where only
    // the overtaking branch is left): the panel must then list them
    const recent = views.filter(v => v.id === mid && v.estimate && v.estimate.sea && Number.isFinite(v.estimate.sea.hs_m)).slice(-3)
      .filter(v => v.estimate.sea.branches.length >= 2);
    // the newest first; a failure reports the newest's differences
    last = null;
    for (const v of recent.reverse()) {
      const d = differences(x, expected(v.estimate.sea));
      if (!d.length) return { x, v };
      if (!last) last = d;
    }
    return null;
  }, 30000, 200).catch(e => { throw new Error(`${e.message}: ${last ? last.join('; ') : 'no view with an estimated sea and several branches reached the page'}`); });
  const sea = match.v.estimate.sea;
  const truth = (await getJson(`${api}/twins/${sim}`)).sea_effective;
  log(`sea panel: Hs ${match.x.hs} (configured ${match.x.hsPrior}), T1 ${match.x.t1} (configured ${match.x.t1Prior}), ω0 ${match.x.omega0}, K_w,fin ${match.x.kwFin}; ${sea.branches.length} branches (${match.x.branches.map(b => `${b.n}: T1 ${b.t1}${b.chosen ? ' chosen' : ''}`).join(', ')}), rule ${sea.branch_rule}; rudder gain "${match.x.rudder}"; roll mode ${match.x.roll.join(' / ')}; the truth's sea_effective: Hs ${truth.hs_m} m, T1 ${truth.t1_s} s, ω0 ${Number(truth.omega0_rad_s).toFixed(3)} rad/s`);

  // the ensemble band on the what-if forecast of the measured twin
  await forecastShowsTheBand(page);
  await sleep(500);
  const shot = opt.screenshot.replace(/(\.png)?$/, '-sea.png');
  await page.screenshot({ path: shot, fullPage: true });
  log(`screenshot: ${shot}`);
}

// "What if…?" at the shortest horizon offered: the request carries "ensemble": 20 and each row
// of the table shows the answer's ensemble mean and its p10 – p90 band, as the server sent them.
async function forecastShowsTheBand(page) {
  const horizons = await page.evaluate(() => [...document.querySelectorAll('#fc-horizon option')].map(o => Number(o.value)));
  const horizon = Math.min(...horizons);
  await page.selectOption('#fc-horizon', String(horizon));
  const answered = page.waitForResponse(r => r.url().endsWith('/forecast') && r.request().method() === 'POST', { timeout: 60000 });
  await page.click('#fc-run');
  const response = await answered;
  const sent = JSON.parse(response.request().postData() || '{}');
  if (sent.ensemble !== 20) throw new Error(`the forecast request asked for ensemble ${sent.ensemble}, expected 20`);
  if (response.status() !== 200) throw new Error(`forecast answered ${response.status()}: ${await response.text()}`);
  const data = await response.json();
  if (!data.ensemble || data.ensemble.n !== 20 || data.ensemble.seeds.length !== 20) throw new Error(`the answer has no 20-member ensemble: ${JSON.stringify(data.ensemble).slice(0, 200)}`);
  await until('the forecast table with its band column', () => page.evaluate(() =>
    !document.getElementById('fc-table').classList.contains('hidden') && !document.getElementById('fc-band-col').classList.contains('hidden')), 10000, 100);
  const rows = await page.evaluate(() => [...document.querySelectorAll('#fc-body tr')].map(tr => [...tr.children].map(td => td.textContent)));
  const label = await page.textContent('#fc-band-col');
  if (!/10–90 % of 20/.test(label)) throw new Error(`band column header "${label}"`);
  // the rows whose metric is shown in degrees with two decimals: mean and band as the server's
  const checks = { 'RMS roll': 'rms_roll_deg', 'RMS roll, no control': 'rms_roll_shadow_deg', 'heading error RMS': 'heading_error_rms_deg' };
  const f2 = v => `${v.toFixed(2)}°`;
  let checked = 0;
  for (const r of rows) {
    if (r.length !== 4 || !/ – /.test(r[3])) throw new Error(`forecast row without a band: ${JSON.stringify(r)}`);
    const name = checks[r[0]];
    if (!name) continue;
    const s = data.ensemble.metrics[name];
    if (r[2] !== f2(s.mean) || r[3] !== `${f2(s.p10)} – ${f2(s.p90)}`) {
      throw new Error(`${r[0]}: the page shows mean ${r[2]}, band ${r[3]}; the server's ensemble has mean ${s.mean}, p10 ${s.p10}, p90 ${s.p90}`);
    }
    checked++;
  }
  if (checked !== 3) throw new Error(`only ${checked} forecast rows checked`);
  const roll = data.ensemble.metrics.rms_roll_deg;
  if (!(roll.p90 > roll.p10)) throw new Error(`the ensemble has no spread in RMS roll: ${JSON.stringify(roll)}`);
  log(`what-if: ${horizon} s ahead, ensemble of ${data.ensemble.n}; ${rows.length} rows with a band, RMS roll mean ${roll.mean.toFixed(2)}° (10–90 % ${roll.p10.toFixed(2)}–${roll.p90.toFixed(2)}°) as the server's`);
}

async function main() {
  const opt = args();
  const chromiumPath = findChromium();
  if (!chromiumPath) {
    console.log('SKIP: no chromium executable (install Debian package `chromium`)');
    return SKIP;
  }
  if (!opt.server || !fs.existsSync(opt.server)) throw new Error(`--server ${opt.server}: no such executable`);
  if (!fs.existsSync(path.join(opt.staticDir, 'vendor', 'uPlot.iife.min.js'))) {
    throw new Error(`${opt.staticDir}/vendor/uPlot.iife.min.js is missing: build the web_static target`);
  }
  let chromium;
  try { ({ chromium } = require('playwright-core')); } catch (e) {
    throw new Error(`playwright-core is not installed (run \`npm ci\` at the repository root): ${e.message}`);
  }

  const server = await startServer(opt.server, opt.staticDir);
  serverProc = server.proc;
  const base = server.base;
  const api = `${base}/api/v1`;
  log(`server at ${base}; chromium ${chromiumPath}; time_scale ${opt.timeScale}`);
  let browser;
  const errors = [];
  try {
    await until('/readyz', async () => (await fetch(`${base}/readyz`).catch(() => ({ ok: false }))).ok, 10000);
    browser = await chromium.launch({ executablePath: chromiumPath, args: CHROMIUM_ARGS });
    const page = await browser.newPage({ viewport: { width: 1440, height: 900 } });
    page.on('console', m => { if (m.type() === 'error') errors.push(`console: ${m.text()}`); });
    page.on('pageerror', e => errors.push(`page: ${e}`));
    await page.goto(`${base}/`, { waitUntil: 'load', timeout: 15000 });
    await until('the connection badge to say Live', async () => /^Live/.test(await page.textContent('#conn-text')), 10000);

    // 0. the forms are built from the served document and presets
    const forms = await checkFormsAgainstTheDocument(page, api);
    log(`forms: ${forms.gains} gain inputs, ${forms.custom} custom-twin fields and ${forms.seas} sea states, each as the server's document and presets say`);

    // 1. create a twin from a preset, at the test's time scale
    await page.fill('#new-time-scale', String(opt.timeScale));
    await page.click('button[data-preset="ss5-90"]');
    const id = await until('the new twin to be watched', () => page.evaluate(() => window.shiptwin.watchedId()), 10000);
    const view = await getJson(`${api}/twins/${id}`);
    if (view.config.time_scale !== opt.timeScale) throw new Error(`twin time_scale ${view.config.time_scale}, expected ${opt.timeScale}`);
    if (view.config.sea.sea_state !== 5 || view.config.sea.encounter_angle_deg !== 90) throw new Error(`preset not applied: ${JSON.stringify(view.config.sea)}`);
    log(`created twin ${id} from preset SS5 90° (time_scale ${view.config.time_scale})`);

    // 0b. a gain at its exclusive minimum (the document's exclusiveMinimum) is refused on the page
    const strict = Object.entries(forms.config).find(([p, s]) => p.startsWith('/controller/') && s.exclusiveMinimum === true);
    if (!strict) throw new Error('the document has no controller gain with an exclusive minimum to try');
    const [strictPointer, strictSchema] = strict;
    await page.click('#controls details > summary');
    const strictSel = `#gains input[data-pointer="${strictPointer}"]`;
    const keep = await page.inputValue(strictSel);
    const eventsBefore = itemsOf(await getJson(`${api}/twins/${id}/events`)).length;
    await page.fill(strictSel, String(strictSchema.minimum));
    await page.click('#gains-apply');
    const refusal = await until('the page to refuse the gain', async () => {
      const t = await page.textContent('#controls-msg');
      return /must be >/.test(t) ? t : null;
    }, 5000, 100);
    await page.fill(strictSel, keep);
    await page.click('#controls details > summary');
    if (itemsOf(await getJson(`${api}/twins/${id}/events`)).length !== eventsBefore) throw new Error('a refused gain reached the server');
    log(`gain ${strictPointer} = ${strictSchema.minimum} refused on the page: "${refusal.replace(/\s+/g, ' ').trim()}"`);

    // 2. the roll chart receives the server's data
    await until('20 points in the roll chart', async () => (await page.evaluate(() => window.shiptwin.chartData('roll')))[0].length >= 20, 15000);
    const roll = await page.evaluate(() => window.shiptwin.chartData('roll'));
    const hist = itemsOf(await getJson(`${api}/twins/${id}/telemetry?last_s=600`));
    const byT = new Map(hist.map(f => [f.t_s, f]));
    let matched = 0;
    for (let i = 0; i < roll[0].length; i++) {
      const f = byT.get(roll[0][i]);
      if (!f) continue;
      if (f.phi_deg !== roll[1][i] || f.phi_shadow_deg !== roll[2][i]) {
        throw new Error(`roll chart point t=${roll[0][i]}: (${roll[1][i]}, ${roll[2][i]}) but the server has (${f.phi_deg}, ${f.phi_shadow_deg})`);
      }
      matched++;
    }
    if (matched < 15) throw new Error(`only ${matched} roll chart points found in the server's telemetry`);
    const rollSpan = Math.max(...roll[1].map(Math.abs));
    if (!(rollSpan > 0)) throw new Error('the roll chart is flat at zero');
    log(`roll chart: ${roll[0].length} points, ${matched} checked equal to the server's frames (max |φ| ${rollSpan.toFixed(3)}°)`);

    // 3. heading through the UI; the ψd series (from the server's telemetry) moves
    const before = await page.evaluate(() => window.shiptwin.chartData('yaw'));
    const psiD0 = before[2][before[2].length - 1];
    const target = psiD0 === 25 ? -25 : 25;
    const tSent = before[0][before[0].length - 1];
    await page.fill('#heading-num', String(target));
    await page.press('#heading-num', 'Enter');
    const moved = await until('the ψd series to move', async () => {
      const y = await page.evaluate(() => window.shiptwin.chartData('yaw'));
      const n = y[0].length;
      return n && Math.abs(y[2][n - 1] - psiD0) > 1e-9 ? y : null;
    }, 10000, 100);
    const n = moved[0].length;
    const tMoved = moved[0][n - 1], psiDNow = moved[2][n - 1];
    const hist2 = itemsOf(await getJson(`${api}/twins/${id}/telemetry?last_s=600`));
    const srv = new Map(hist2.map(f => [f.t_s, f]));
    let checkedPsiD = 0;
    for (let i = 0; i < n; i++) {
      const f = srv.get(moved[0][i]);
      if (!f) continue;
      const shown = moved[2][i];
      const expect = f.psi_d_deg + 360 * Math.round((f.psi_deg - f.psi_d_deg) / 360);
      if (shown !== expect) {
        const ctx = [];
        for (let k = Math.max(0, i - 4); k < Math.min(n, i + 5); k++) { const g = srv.get(moved[0][k]); ctx.push(`t=${moved[0][k]} chart=${moved[2][k]} srv=${g ? g.psi_d_deg + '/seq' + g.seq : '-'}`); }
        const evs = itemsOf(await getJson(`${api}/twins/${id}/events`)).map(e => `${e.kind}@${e.t_s}`);
        const dup = hist2.filter(g => g.t_s === moved[0][i]).map(g => `seq${g.seq}:${g.psi_d_deg}`);
        throw new Error(`ψd chart point t=${moved[0][i]}: ${shown}, server frame has psi_d_deg ${f.psi_d_deg}; tSent=${tSent} n=${n} ctx: ${ctx.join(' | ')}; events ${evs.join(',')}; dup ${dup.join(',')}`);
      }
      checkedPsiD++;
    }
    if (checkedPsiD < 10) throw new Error(`only ${checkedPsiD} ψd points found in the server's telemetry`);
    // the change is in the first frame after the server applied it (its setpoint_changed event)
    const events = itemsOf(await getJson(`${api}/twins/${id}/events`)).filter(e => e.kind === 'setpoint_changed');
    if (!events.length) throw new Error('the server logged no setpoint_changed event');
    const ev = events[events.length - 1];
    let firstMoved = null;
    for (let i = 0; i < n; i++) if (moved[0][i] >= tSent && Math.abs(moved[2][i] - psiD0) > 1e-9) { firstMoved = moved[0][i]; break; }
    const framePeriod = 1 / view.config.telemetry_hz;
    if (firstMoved === null || firstMoved > ev.t_s + framePeriod + 1e-9) {
      throw new Error(`ψd changed in the chart at t=${firstMoved}, more than one frame after the server's event at t=${ev.t_s}`);
    }
    const final = await until(`ψd to reach ${target}°`, async () => {
      const y = await page.evaluate(() => window.shiptwin.chartData('yaw'));
      const v = y[2][y[2].length - 1];
      return Math.abs(v - target) < 1e-6 ? v : null;
    }, 10000, 100);
    log(`heading: typed ${target}°; server event setpoint_changed at t=${ev.t_s.toFixed(2)} s, first ψd point moved at t=${firstMoved.toFixed(2)} s (from ${psiD0}° to ${psiDNow}°; seen by the test at t=${tMoved.toFixed(2)} s), reached ${final}°; ${checkedPsiD} points equal to the server's psi_d_deg`);

    // 3b. waves fixed in space, then a turn: the arrow follows the server's wave direction β
    await page.selectOption('#enc-mode', 'follows_heading');
    await page.click('#sea-apply');
    const fh = await until('the twin to report follows_heading and a wave direction', async () => {
      const v = await getJson(`${api}/twins/${id}`);
      return v.config.sea.encounter_mode === 'follows_heading' && Number.isFinite(v.sea_effective.wave_direction_deg) ? v : null;
    }, 10000);
    const beta = fh.sea_effective.wave_direction_deg, setAngle = fh.config.sea.encounter_angle_deg;
    const topView = () => page.evaluate(() => ({
      transform: document.getElementById('tv-waves').getAttribute('transform'),
      hidden: document.getElementById('tv-waves').classList.contains('hidden'),
      text: document.getElementById('tv-values').textContent,
    }));
    const psiShown0 = Number(/ψ (-?[0-9.]+)°/.exec((await topView()).text)[1]);
    // 45° to port of where the ship points now (it may still be turning to the last setpoint):
    // the encounter angle goes from beam towards bow seas, away from following seas
    const turnTo = Math.round(wrap180(psiShown0 - 45));
    await page.fill('#heading-num', String(turnTo));
    await page.press('#heading-num', 'Enter');
    const chis = new Set();
    let last = null, turned = 0;
    await until('the ship to turn 30° with the arrow on β', async () => {
      const tv = await topView();
      const psi = Number(/ψ (-?[0-9.]+)°/.exec(tv.text)[1]);
      const m = /β (-?[0-9.]+)° \(wave direction\) · χ (-?[0-9.]+)° \(encounter\)/.exec(tv.text);
      const rot = /^rotate\((-?[0-9.e+-]+)\)$/.exec(tv.transform || '');
      if (tv.hidden || !m || !rot) throw new Error(`top view without the wave direction: "${tv.text}", transform ${tv.transform}`);
      if (Math.abs(Number(rot[1]) - wrap360(beta)) > 1e-6) throw new Error(`wave arrow at ${rot[1]}°, the server's wave direction β is ${beta}° (ψ ${psi}°)`);
      if (Number(m[1]) !== Number(wrap360(beta).toFixed(1))) throw new Error(`read-out β ${m[1]}°, the server's is ${beta}°`);
      const chi = wrap180(beta - psi);
      if (Math.abs(wrap180(Number(m[2]) - chi)) > 0.15 + 1e-9) throw new Error(`read-out χ ${m[2]}° at ψ ${psi}°: β − ψ is ${chi.toFixed(2)}°`);
      chis.add(m[2]);
      last = { psi, chi: Number(m[2]) };
      turned = Math.abs(wrap180(psi - psiShown0));
      return turned >= 30;
    }, 40000, 150).catch(async e => {
      const v = await getJson(`${api}/twins/${id}`);
      throw new Error(`${e.message}: turned ${turned.toFixed(1)}° from ${psiShown0}° (top view "${(await topView()).text}"); the server has setpoint ${v.config.heading.setpoint_deg}°, ψ ${v.state.psi_deg}°, mode ${v.config.controller.mode}; page message "${await page.textContent('#controls-msg')}"`);
    });
    const oldArrowError = Math.abs(wrap180(last.psi + setAngle - beta));
    if (oldArrowError < 20) throw new Error(`the turn (${turned.toFixed(1)}°) was too small to tell the arrow from ψ + the set angle`);
    if (chis.size < 2) throw new Error(`the read-out's χ did not change during the turn (${[...chis]})`);
    log(`follows_heading: β ${beta.toFixed(1)}°; the ship turned ${turned.toFixed(1)}° towards ${turnTo}°, the arrow stayed on β and χ went through ${chis.size} values to ${last.chi}° (= β − ψ; ψ + the set angle would be ${oldArrowError.toFixed(0)}° off)`);

    // 4. controller off: the windowed RSR(φ) falls
    const rsrText = async () => {
      const m = /(-?[0-9.]+)\s*%/.exec(await page.textContent('#r-rsr'));
      return m ? Number(m[1]) : null;
    };
    const windowS = view.config.metrics_window_s || 60;
    const on = await until('the VSC window RSR(φ) to be established (> 50 %, window full)', async () => {
      const v = await getJson(`${api}/twins/${id}`);
      const r = await rsrText();
      return v.t_s > windowS + 10 && r !== null && r > 50 ? { r, t: v.t_s } : null;
    }, 60000, 250);
    log(`VSC on: RSR(φ) read-out ${on.r} % at t=${on.t.toFixed(1)} s (window ${windowS} s)`);
    await page.click('#mode-seg button[data-mode="off"]');
    await until('the twin to report mode off', async () => (await getJson(`${api}/twins/${id}`)).config.controller.mode === 'off', 5000);
    const off = await until('the windowed RSR(φ) read-out to fall below 20 %', async () => {
      const r = await rsrText();
      return r !== null && r < 20 ? r : null;
    }, 60000, 250);
    const m = await getJson(`${api}/twins/${id}/metrics`);
    const srvRsr = m.window.rsr_roll_pct;
    if (!(srvRsr < on.r - 20)) throw new Error(`server's window RSR ${srvRsr} % did not fall from ${on.r} %`);
    log(`controller off: RSR(φ) read-out fell from ${on.r} % to ${off} % (server window metrics now ${srvRsr.toFixed(1)} %)`);

    // 4b. the what-if forecast: an ensemble, its mean and 10-90 % band on every row
    await forecastShowsTheBand(page);

    // 5. screenshot with the 5-min window (back-filled from the history), so it shows the VSC
    // period, the heading step and the roll growing after the switch-off; no console errors
    await page.click('#window-seg button[data-window="300"]');
    await until('the 5-min window to be back-filled', async () => {
      const r = await page.evaluate(() => window.shiptwin.chartData('roll'));
      return r[0].length && r[0][0] < on.t - windowS;
    }, 10000);
    await sleep(800);
    fs.mkdirSync(path.dirname(opt.screenshot), { recursive: true });
    await page.screenshot({ path: opt.screenshot, fullPage: true });
    log(`screenshot: ${opt.screenshot}`);
    // 6. the custom form sends what it was given at the fields' pointers: a numeric field of
    // each object of TwinConfig that has a bounded one, inside its range and off its default
    const picks = [];
    const otherSource = p => { const src = sourcesAt(forms.doc, p); return src !== null && !src.includes('simulated'); };
    for (const [p, sch] of Object.entries(forms.config)) {
      const group = p.split('/')[1];
      if (otherSource(p)) continue;
      if (p.split('/').length === 3 && sch.type === 'number' && Number.isFinite(sch.minimum) && Number.isFinite(sch.maximum) && !picks.some(x => x.group === group)) {
        const at = f => Number((sch.minimum + f * (sch.maximum - sch.minimum)).toPrecision(3));
        picks.push({ group, pointer: p, value: at(0.3) === sch.default ? at(0.7) : at(0.3) });
      }
    }
    await page.click('details.custom > summary');
    await page.evaluate(() => document.querySelectorAll('#custom-fields details').forEach(d => { d.open = true; }));
    // the fields of measured twins only are hidden (and not sent) until the form's source is measured
    const measuredOnly = Object.keys(forms.config).filter(otherSource);
    if (measuredOnly.length) {
      const shown = async () => page.evaluate(ps => ps.map(p => {
        const el = document.querySelector(`#custom-fields [data-pointer="${p}"]`);
        return el && !el.disabled && el.offsetParent !== null;
      }), measuredOnly);
      if ((await shown()).some(Boolean)) throw new Error(`custom form: fields of another source shown for a simulated twin: ${measuredOnly}`);
      await page.selectOption('#custom-fields [data-pointer="/source"]', 'measured');
      const now = await shown();
      if (!now.every(Boolean)) throw new Error(`custom form: with source measured these are still hidden: ${measuredOnly.filter((p, i) => !now[i])}`);
      await page.selectOption('#custom-fields [data-pointer="/source"]', '');
      if ((await shown()).some(Boolean)) throw new Error('custom form: the measured-only fields stayed after going back to the default source');
      log(`custom form: ${measuredOnly.length} fields of measured twins only (${measuredOnly.slice(0, 3).join(', ')}, …) shown only with source measured`);
    }
    await page.fill('#custom-fields [data-pointer="/id"]', 'e2e-custom');
    for (const x of picks) await page.fill(`#custom-fields [data-pointer="${x.pointer}"]`, String(x.value));
    await page.click('#custom-form button[type=submit]');
    await until('the custom twin to be watched', () => page.evaluate(() => window.shiptwin.watchedId() === 'e2e-custom'), 10000);
    const made = await getJson(`${api}/twins/e2e-custom`);
    for (const x of picks) {
      const got = x.pointer.split('/').slice(1).reduce((o, k) => o[k], made.config);
      if (got !== x.value) throw new Error(`custom form: ${x.pointer} ${x.value} was sent, the twin has ${got}`);
    }
    log(`custom form: created e2e-custom with ${picks.map(x => `${x.pointer} = ${x.value}`).join(', ')}`);

    // 7. a measured twin following the preset twin
    await followWithMeasuredTwin(page, api, id, forms, opt);

    // 8. the roll polar of the preset twin
    await runPolar(page, api, id, forms, opt);

    // 9. the estimated sea of a measured twin in following quartering seas
    await estimatedSea(page, api, opt);

    const canvases = await page.evaluate(() => document.querySelectorAll('canvas').length);
    if (canvases < 5) throw new Error(`${canvases} chart canvases, expected 5`);
    if (errors.length) throw new Error(`${errors.length} browser console error(s):\n${errors.join('\n')}`);
    log(`PASS (time_scale ${opt.timeScale}, ${canvases} charts, no console errors)`);
    return 0;
  } catch (e) {
    if (errors.length) console.log(`browser console errors:\n${errors.join('\n')}`);
    console.log(`server output (tail):\n${server.output().split('\n').slice(-15).join('\n')}`);
    throw e;
  } finally {
    if (browser) await browser.close().catch(() => {});
    server.proc.kill('SIGTERM');
    await Promise.race([new Promise(r => server.proc.once('exit', r)), sleep(10000)]);
    if (server.proc.exitCode === null) server.proc.kill('SIGKILL');
  }
}

let serverProc = null;
const watchdog = setTimeout(() => {
  console.log(`FAIL: the test took over ${TOTAL_TIMEOUT_MS / 1000} s`);
  if (serverProc && serverProc.exitCode === null) serverProc.kill('SIGKILL');
  process.exit(1);
}, TOTAL_TIMEOUT_MS);
main().then(code => { clearTimeout(watchdog); process.exit(code); },
  e => { clearTimeout(watchdog); console.log(`FAIL: ${e.message}`); process.exit(1); });
