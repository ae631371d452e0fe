// The estimated sea of a measured twin on the dashboard (web_static/js/sea.js): the value ± 2 sd
// texts, nulls and standard deviations without a finite value, the rudder gain the data did not
// pin, the roll mode, every following-sea branch with the chosen one and its rule, and when the
// panel is shown at all.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  BRANCH_RULE_WORDS, branchRows, branchSummary, chosenBranch, decimalsFor, pmText, rollModeRows,
  seaPanelModel, seaRows, valueText,
} from '../../../web_static/js/sea.js';

// The shape of the contract's example (/work/coord/contract.md, docs/api.md "Measured twins"),
// numbers changed so that nothing here depends on a real sea.
function sea(over = {}) {
  return {
    omega0_rad_s: 0.6412, omega0_sd_rad_s: 0.0125,
    kw_fin: 27350.0, kw_fin_sd: 1520.0,
    wave_fin_sigma_n: 14120.0,
    kw_rudder: 0.0041, kw_rudder_sd: 0.0021,
    rudder_observable: false,
    roll_mode: {
      estimated: true, restoring_scale: 1.052, restoring_scale_sd: 0.1, damping_scale: 0.904, damping_scale_sd: 0.11,
      natural_frequency_rad_s: 0.7123, damping_ratio: 0.0815,
    },
    steady: { rudder_offset_deg: -0.307, rudder_offset_sd_deg: 0.014, fin_force_offset_n: -1536, fin_force_offset_sd_n: 202 },
    prior: { omega0_rad_s: 0.6, kw_fin: 30000.0, kw_rudder: 0.005, hs_m: 2.5, t1_s: 7.5 },
    hs_m: 2.34, hs_sd_m: 0.21, t1_s: 7.93, t1_sd_s: 0.31,
    branch: 0,
    branch_rule: 'nearest_prior_t1',
    branches: [{ omega_wave_rad_s: 0.6472, t1_s: 7.49, t1_sd_s: 0.2, hs_m: 2.4, hs_sd_m: 0.2, preset: 5, in_calibration: true }],
    note: null,
    ...over,
  };
}
const measured = s => ({ id: 'm', config: { source: 'measured' }, estimate: { tracking: 'tracking', sea: s } });
const byKey = rows => Object.fromEntries(rows.map(r => [r.key, r]));

test('a value with ± 2 sd, the band the charts draw; "—" without a value; no finite sd is "± —"', () => {
  assert.equal(pmText(2.34, 0.21, { digits: 2, unit: 'm' }), '2.34 ± 0.42 m');
  assert.equal(pmText(27350, 1520, { digits: 1, unit: 'kN√s', scale: 1000 }), '27.4 ± 3.0 kN√s');
  assert.equal(pmText(7.93, 0, { digits: 1, unit: 's' }), '7.9 ± 0.0 s', 'a zero sd is a value');
  assert.equal(pmText(1, 0.5, { digits: 1, k: 1 }), '1.0 ± 0.5', 'k sd');
  // an sd the server could not give a finite value (JSON has no Infinity: null), or a bad one
  for (const sd of [null, undefined, Infinity, -Infinity, NaN, -0.1, '0.2']) {
    assert.equal(pmText(7.93, sd, { digits: 1, unit: 's' }), '7.9 s ± —', String(sd));
  }
  for (const v of [null, undefined, Infinity, NaN, '2.3']) assert.equal(pmText(v, 0.2, { unit: 'm' }), '—', String(v));
  assert.equal(pmText(-0.001, 0.2, { digits: 2 }), '0.00 ± 0.40', 'no -0');
  assert.equal(valueText(0.64, { digits: 3, unit: 'rad/s' }), '0.640 rad/s');
  assert.equal(valueText(null, { unit: 'rad/s' }), '—');
  assert.equal(valueText(Infinity), '—');
});

test('a gain of a few thousandths keeps three significant digits', () => {
  assert.equal(decimalsFor(0.005), 5);
  assert.equal(decimalsFor(0.0499), 4);
  assert.equal(decimalsFor(27000), 0);
  assert.equal(decimalsFor(1.5), 2);
  assert.equal(decimalsFor(-0.2), 3);
  assert.equal(decimalsFor(0), 3, 'fallback');
  assert.equal(decimalsFor(null, 3, 4), 4, 'fallback');
  assert.equal(decimalsFor(1e-300), 10, 'capped');
});

test('the sea rows: every quantity with ± 2 sd and the configured prior beside it', () => {
  const rows = seaRows(sea({ rudder_observable: true }));
  assert.deepEqual(rows.map(r => r.key), ['omega0', 'kw_fin', 'wave_fin_sigma', 'hs', 't1', 'kw_rudder', 'rudder_offset', 'fin_offset']);
  const r = byKey(rows);
  assert.equal(r.omega0.value, '0.641 ± 0.025 rad/s');
  assert.equal(r.omega0.prior, '0.600 rad/s');
  assert.equal(r.kw_fin.value, '27.4 ± 3.0 kN√s');
  assert.equal(r.kw_fin.prior, '30.0 kN√s');
  assert.equal(r.wave_fin_sigma.value, '14.1 kN', 'no sd in the contract: the value alone');
  assert.equal(r.wave_fin_sigma.prior, '', 'no configured value to show');
  assert.equal(r.hs.value, '2.34 ± 0.42 m');
  assert.equal(r.hs.prior, '2.50 m');
  assert.equal(r.t1.value, '7.9 ± 0.6 s');
  assert.equal(r.t1.prior, '7.5 s');
  assert.equal(r.kw_rudder.value, '0.00410 ± 0.00420 rad√s', 'digits from the prior 0.005');
  assert.equal(r.kw_rudder.prior, '0.00500 rad√s');
  assert.equal(r.rudder_offset.value, '-0.31 ± 0.03 °');
  assert.equal(r.rudder_offset.prior, '0.00 °', 'the model has no steady moment');
  assert.equal(r.fin_offset.value, '-1.54 ± 0.40 kN');
  for (const x of rows) {
    assert.ok(x.label.length > 1 && x.title.length > 10, `${x.key} has a label and an explanation`);
  }
});

test('the rudder gain the data did not pin says "not observable", keeping its numbers', () => {
  const r = byKey(seaRows(sea()));
  assert.equal(r.kw_rudder.value, 'not observable (0.00410 ± 0.00420 rad√s)');
  assert.equal(r.kw_rudder.flag, 'not observable');
  assert.equal(r.kw_rudder.prior, '0.00500 rad√s');
  assert.doesNotMatch(byKey(seaRows(sea({ rudder_observable: true }))).kw_rudder.value, /not observable/);
  assert.equal(byKey(seaRows(sea({ rudder_observable: true }))).kw_rudder.flag, undefined);
  assert.doesNotMatch(byKey(seaRows(sea({ rudder_observable: null }))).kw_rudder.value, /not observable/, 'null: not known yet, not false');
  // not observable and not known yet
  assert.equal(byKey(seaRows(sea({ kw_rudder: null, kw_rudder_sd: null }))).kw_rudder.value, 'not observable (—)');
});

test('nulls render as "—", in the estimate and in the prior', () => {
  const empty = sea({
    omega0_rad_s: null, omega0_sd_rad_s: null, kw_fin: null, kw_fin_sd: null, wave_fin_sigma_n: null,
    kw_rudder: null, kw_rudder_sd: null, rudder_observable: null, hs_m: null, hs_sd_m: null, t1_s: null, t1_sd_s: null,
    prior: { omega0_rad_s: null, kw_fin: null, kw_rudder: null, hs_m: null, t1_s: null },
    roll_mode: { estimated: true, restoring_scale: null, restoring_scale_sd: null, damping_scale: null, damping_scale_sd: null, natural_frequency_rad_s: null, damping_ratio: null },
    steady: { rudder_offset_deg: null, rudder_offset_sd_deg: null, fin_force_offset_n: null, fin_force_offset_sd_n: null },
    branch: null, branches: [],
  });
  for (const r of seaRows(empty)) {
    assert.equal(r.value, '—', `${r.key} value`);
    // the steady offsets' prior is the model's 0, not a value of the configured sea
    const steady = r.key === 'rudder_offset' || r.key === 'fin_offset';
    assert.ok(steady ? /^0\.00 /.test(r.prior) : r.prior === '—' || r.prior === '', `${r.key} prior "${r.prior}"`);
  }
  for (const r of rollModeRows(empty)) assert.equal(r.value, '—', r.key);
  // no prior object at all, and no sea object at all
  assert.ok(seaRows(sea({ prior: null })).filter(r => r.prior !== '' && !/offset/.test(r.key)).every(r => r.prior === '—'));
  assert.ok(seaRows(null).every(r => r.value === '—'));
  // a T1 the inversion could not bound (at the frequency floor): its value, its sd "—"
  assert.equal(byKey(seaRows(sea({ t1_sd_s: null, hs_sd_m: null }))).t1.value, '7.9 s ± —');
  assert.equal(byKey(seaRows(sea({ t1_sd_s: null, hs_sd_m: null }))).hs.value, '2.34 m ± —');
});

test('the roll mode: scales with ± 2 sd beside the model\'s 1, then the frequency and damping ratio', () => {
  const r = byKey(rollModeRows(sea()));
  assert.deepEqual(Object.keys(r), ['restoring_scale', 'damping_scale', 'natural_frequency', 'damping_ratio']);
  assert.equal(r.restoring_scale.value, '1.05 ± 0.20');
  assert.equal(r.damping_scale.value, '0.90 ± 0.22');
  assert.match(r.restoring_scale.prior, /^1 /);
  assert.match(r.damping_scale.prior, /^1 /);
  assert.equal(r.natural_frequency.value, '0.712 rad/s');
  assert.equal(r.damping_ratio.value, '0.082');
  assert.equal(r.natural_frequency.prior, '');
  // not estimated (sea_estimation.roll_mode false): the scales say so, the mode is still shown
  const off = byKey(rollModeRows(sea({ roll_mode: { estimated: false, restoring_scale: 1, restoring_scale_sd: null, damping_scale: 1, damping_scale_sd: null, natural_frequency_rad_s: 0.7, damping_ratio: 0.07 } })));
  assert.equal(off.restoring_scale.value, 'not estimated');
  assert.equal(off.damping_scale.value, 'not estimated');
  assert.equal(off.natural_frequency.value, '0.700 rad/s');
  // a scale whose sd has no finite value
  assert.equal(byKey(rollModeRows(sea({ roll_mode: { ...sea().roll_mode, damping_scale_sd: null } }))).damping_scale.value, '0.90 ± —');
  assert.ok(rollModeRows(sea({ roll_mode: null })).every(x => x.value === '—'));
});

// Three branches, as in following seas: rising side, falling side, overtaking.
const three = over => sea({
  encounter_note: undefined,
  branch: 1,
  branches: [
    { omega_wave_rad_s: 0.6472, t1_s: 7.49, t1_sd_s: 0.2, hs_m: 2.4, hs_sd_m: 0.2, preset: 5, in_calibration: true },
    { omega_wave_rad_s: 1.3341, t1_s: 3.63, t1_sd_s: 0.11, hs_m: 0.92, hs_sd_m: null, preset: 2, in_calibration: true },
    { omega_wave_rad_s: 2.35, t1_s: 2.06, t1_sd_s: 0.05, hs_m: 0.3, hs_sd_m: 0.04, preset: 1, in_calibration: false, overtaking: true },
  ],
  ...over,
});

test('every branch is listed, the chosen one marked', () => {
  const rows = branchRows(three());
  assert.equal(rows.length, 3);
  assert.deepEqual(rows.map(r => r.chosen), [false, true, false]);
  assert.deepEqual(rows.map(r => r.index), [0, 1, 2]);
  assert.deepEqual(rows[0].cells, ['1', '0.647 rad/s', '7.5 ± 0.4 s', '2.40 ± 0.40 m', 'SS5 · T1 inside', '']);
  assert.deepEqual(rows[1].cells, ['2', '1.334 rad/s', '3.6 ± 0.2 s', '0.92 m ± —', 'SS2 · T1 inside', '◀ chosen']);
  assert.equal(rows[2].cells[4], 'SS1 · T1 outside');
  assert.equal(rows[2].cells[1], '2.350 rad/s, overtaking', 'the ship outruns these waves');
  assert.equal(branchRows(three({ branches: [{ ...three().branches[0], overtaking: false }] }))[0].cells[1], '0.647 rad/s');
  assert.equal(branchRows(three({ branches: [{ ...three().branches[0], beyond_peak: true }] }))[0].cells[1],
    '0.647 rad/s, the peak (the estimate lies above it)', 'an estimate above the peak of following seas');
  assert.deepEqual(branchRows(three({ branch: null })).map(r => r.chosen), [false, false, false], 'none chosen');
  assert.deepEqual(branchRows(three({ branch: 3 })).map(r => r.chosen), [false, false, false], 'an index outside the list');
  assert.equal(chosenBranch(three({ branch: 1.5 })), null);
  assert.equal(chosenBranch(three({ branch: -1 })), null);
  assert.equal(chosenBranch(three()), 1);
  assert.deepEqual(branchRows(sea({ branches: null })), []);
  const blank = branchRows(sea({ branches: [{ omega_wave_rad_s: null, t1_s: null, t1_sd_s: null, hs_m: null, hs_sd_m: null, preset: null, in_calibration: null }], branch: 0 }));
  assert.deepEqual(blank[0].cells, ['1', '—', '—', '—', '— · —', '◀ chosen']);
});

test('the sentence names how many branches, the chosen one and the rule', () => {
  const s = branchSummary(three());
  assert.match(s, /^3 branches: in following seas/);
  assert.match(s, /Chosen: 2, by the rule nearest_prior_t1 \(the branch whose T1 is nearest the configured T1, 7\.5 s\)\.$/);
  assert.equal(BRANCH_RULE_WORDS.nearest_prior_t1, 'the branch whose T1 is nearest the configured T1');
  assert.match(branchSummary(three({ branch_rule: 'largest_hs' })), /Chosen: 2, by the rule largest_hs\.$/, 'a rule without words is named as it is');
  assert.match(branchSummary(three({ branch_rule: 'constructor' })), /by the rule constructor\.$/, 'not a property of every object');
  assert.match(branchSummary(three({ branch_rule: null })), /by a rule the server does not name\.$/);
  assert.match(branchSummary(three({ prior: null })), /nearest the configured T1\)\.$/, 'no prior T1 to quote');
  assert.match(branchSummary(three({ branch: null })), /; none is chosen\.$/);
  assert.match(branchSummary(sea()), /^One branch: /);
  assert.equal(branchSummary(sea({ branch: null })), 'One branch, not chosen.');
  assert.match(branchSummary(sea({ branches: [], branch: null })), /^No branch/);
  assert.equal(branchSummary(null), '');
});

test('the panel is shown for a measured twin whose estimate has a sea, waiting while it is null', () => {
  assert.deepEqual(seaPanelModel(null), { show: false });
  assert.equal(seaPanelModel({ config: { source: 'simulated' }, estimate: { sea: sea() } }).show, false, 'a simulated twin');
  assert.equal(seaPanelModel({ config: { source: 'measured' }, estimate: { tracking: 'tracking' } }).show, false, 'sea estimation off: no member');
  assert.equal(seaPanelModel({ config: { source: 'measured' } }).show, false, 'no estimate');
  const wait = seaPanelModel(measured(null));
  assert.equal(wait.show, true);
  assert.equal(wait.waiting, true);
  assert.deepEqual(wait.rows, []);
  const m = seaPanelModel(measured(three({ note: 'omega0 at the 0.20 rad/s floor: T1 is not determined' })));
  assert.equal(m.show, true);
  assert.equal(m.waiting, false);
  assert.equal(m.rows.length, 8);
  assert.equal(m.roll.length, 4);
  assert.equal(m.branches.length, 3);
  assert.match(m.summary, /^3 branches/);
  assert.match(m.note, /floor/);
  assert.equal(seaPanelModel(measured(sea({ note: 7 }))).note, '', 'a note is a string');
  // the Hs and T1 rows are the chosen branch's, as the server gives them
  const r = byKey(m.rows);
  assert.equal(r.hs.value, '2.34 ± 0.42 m');
  assert.equal(r.t1.value, '7.9 ± 0.6 s');
});
