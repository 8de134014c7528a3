// Dimension a part: upload (or choose) → preview → task → job with live progress → result.

import { api, ApiError } from './api.js';
import { $, $$, el, fmt, sig, clearProblems, showProblem, showBoxProblem, hideBox, showPicture, reveal } from './ui.js';
import { HeatMap } from './heatmap.js';

const state = { part: null, grippers: [], ejectors: [], job: null, result: null, grids: new Map(), viewer: null, events: null };

// ---------- 1. the part ----------

export async function initFlow() {
  const form = $('#upload-form');
  const input = $('#part-file');
  const zone = $('#dropzone');
  input.addEventListener('change', () => chosen(input.files[0]));
  for (const name of ['dragenter', 'dragover']) {
    zone.addEventListener(name, (e) => { e.preventDefault(); zone.classList.add('over'); });
  }
  for (const name of ['dragleave', 'drop']) zone.addEventListener(name, () => zone.classList.remove('over'));
  zone.addEventListener('drop', (e) => {
    e.preventDefault();
    const file = e.dataTransfer.files[0];
    if (file) {
      const transfer = new DataTransfer();
      transfer.items.add(file);
      input.files = transfer.files;
      chosen(file);
    }
  });
  form.addEventListener('submit', (e) => { e.preventDefault(); upload(); });
  $('#part-use').addEventListener('click', () => {
    const id = Number($('#part-select').value);
    const part = state.parts.find((p) => p.id === id);
    if (part) usePart(part);
  });
  $('#task-form').addEventListener('submit', (e) => { e.preventDefault(); submitTask(); });
  for (const radio of $$('input[name="mode"]')) radio.addEventListener('change', modeChanged);
  $('#heat-config').addEventListener('change', () => showGrid(Number($('#heat-config').value)));
  $('#tab-2d').addEventListener('click', () => layoutTab('2d'));
  $('#tab-3d').addEventListener('click', () => layoutTab('3d'));
  for (const tab of $$('[role="tab"]')) {
    tab.addEventListener('keydown', (e) => {
      if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
        e.preventDefault();
        const other = tab.id === 'tab-2d' ? $('#tab-3d') : $('#tab-2d');
        other.focus();
        other.click();
      }
    });
  }
  state.heat = new HeatMap($('#heatmap'), $('#heat-tip'), $('#heat-legend'));
  await Promise.all([loadParts(), loadTaskChoices()]);
}

function chosen(file) {
  $('#file-chosen').textContent = file ? `${file.name} (${fmt(file.size / 1e6, 1)} MB)` : 'No file chosen';
  if (file && !$('#part-name').value) $('#part-name').value = file.name.replace(/\.[^.]+$/, '');
}

async function loadParts(selectId) {
  const select = $('#part-select');
  try {
    const page = await api('/v1/parts?limit=200');
    state.parts = page.items;
    select.replaceChildren(...page.items.map((p) => el('option', { value: p.id }, `${p.id}: ${p.name || 'unnamed'} (${fmt(p.face_count)} faces)`)));
    if (selectId) select.value = selectId;
    $('#part-use').disabled = !page.items.length;
    if (!page.items.length) select.append(el('option', { value: '' }, 'no stored parts yet'));
  } catch (err) {
    select.replaceChildren(el('option', { value: '' }, 'the parts could not be listed'));
    showBoxProblem($('#global-problem'), err);
  }
}

async function upload() {
  const form = $('#upload-form');
  clearProblems(form);
  const file = $('#part-file').files[0];
  if (!file) {
    showProblem(form, new ApiError(422, { status: 422, title: 'No file', errors: [{ field: 'file', problem: 'choose a mesh file first' }] }));
    return;
  }
  const data = new FormData();
  data.append('file', file, file.name);
  for (const name of ['name', 'units', 'mass_kg', 'roughness_rz_um', 'center_of_mass_mm', 'grip_side']) {
    const value = form.elements[name].value.trim();
    if (value) data.append(name, value);
  }
  const button = $('#upload-button');
  button.disabled = true;
  button.textContent = 'Uploading…';
  performance.mark('gripdb-upload-start');
  try {
    const part = await api('/v1/parts', { method: 'POST', body: data, key: true });
    // the preview first; the list of stored parts (now with this one) meanwhile
    await Promise.all([usePart(part), loadParts(part.id)]);
  } catch (err) {
    showProblem(form, err)?.focus?.();
  } finally {
    button.disabled = false;
    button.textContent = 'Upload the part';
  }
}

// ---------- 2. the preview ----------

export async function usePart(part) {
  state.part = part;
  $('#step-preview').hidden = false;
  $('#step-task').hidden = false;
  $('#preview-name').textContent = `${part.name || 'part'} (part ${part.id})`;
  $('#preview-facts').textContent = [
    `${fmt(part.face_count)} triangles`, `units ${part.units}`,
    part.mass_kg ? `${sig(part.mass_kg)} kg` : 'no mass given',
    part.roughness_rz_um !== null ? `Rz ${sig(part.roughness_rz_um)} µm` : 'no roughness given',
    part.center_of_mass_mm ? `centre of mass ${part.center_of_mass_mm.map((v) => fmt(v)).join(', ')} mm` : 'centre of mass: the area centroid',
  ].join(' · ');
  const box = $('#preview-box');
  box.replaceChildren(el('p', { class: 'muted' }, 'Drawing the part (the first time takes a few seconds)…'));
  reveal($('#step-preview'));
  const shown = await showPicture(box, `/v1/parts/${part.id}/preview.svg`,
    `Preview of ${part.name || 'the part'}: outline, holes, graspable area, surface classes and centre of mass, axes in mm`, api);
  if (shown) {
    shown.img.id = 'preview-image';
    performance.mark('gripdb-preview-shown');
  }
  $('#load-mass').placeholder = part.mass_kg ? `the part's ${sig(part.mass_kg)} kg` : 'needed: the part has none';
  $('#task-roughness').placeholder = part.roughness_rz_um !== null ? `the part's ${sig(part.roughness_rz_um)} µm` : 'needed: the part has none';
}

// ---------- 3. the task ----------

async function loadTaskChoices() {
  try {
    const [grippers, ejectors] = await Promise.all([api('/v1/grippers?limit=1000'), api('/v1/ejectors?limit=1000')]);
    state.grippers = grippers.items;
    state.ejectors = ejectors.items;
  } catch (err) {
    showBoxProblem($('#global-problem'), err);
    return;
  }
  const diameters = [...new Set(state.grippers.map((g) => g.diameter_mm))].sort((a, b) => a - b);
  const preset = new Set([30, 40, 50]);
  $('#diameter-checks').replaceChildren(...diameters.map((d, k) => el('label', {},
    el('input', { type: 'checkbox', name: 'diameters_mm', value: d, checked: preset.has(d) || (k < 3 && diameters.every((x) => !preset.has(x))) }),
    ` ${fmt(d, d % 1 ? 1 : 0)} mm`)));
  $('#ejector-checks').replaceChildren(...state.ejectors.map((e) => el('label', { title: e.source || '' },
    el('input', { type: 'checkbox', name: 'ejector_ids', value: e.id, checked: true }),
    ` ${e.name} `, el('span', { class: 'muted' }, `(${fmt(e.suction_flow_l_min)} l/min${e.curve ? ', curve' : ''})`))));
}

function modeChanged() {
  const mode = $('input[name="mode"]:checked').value;
  $('#mode-reference').hidden = mode !== 'reference';
  $('#mode-load').hidden = mode !== 'load';
}

/** The request from the form; numbers as typed (the service checks the bounds and its problems
 *  are shown next to the fields), a client-side problem for what is not a number at all. */
function taskRequest(form) {
  const errors = [];
  const number = (name, { optional = false, integer = false } = {}) => {
    const text = form.elements[name].value.trim().replace(',', '.');
    if (!text) {
      if (!optional) errors.push({ field: name, problem: 'is required' });
      return undefined;
    }
    const value = Number(text);
    if (!Number.isFinite(value)) errors.push({ field: name, problem: 'must be a number', value: text });
    else if (integer && !Number.isInteger(value)) errors.push({ field: name, problem: 'must be a whole number', value: text });
    return value;
  };
  const counts = form.elements.cup_counts.value.split(/[,;\s]+/).filter(Boolean).map((s) => Number(s));
  if (!counts.length) errors.push({ field: 'cup_counts', problem: 'needs at least one count' });
  counts.forEach((n, k) => { if (!Number.isInteger(n)) errors.push({ field: `cup_counts.${k}`, problem: 'must be whole numbers, e.g. 3, 4, 5' }); });
  const diameters = $$('input[name="diameters_mm"]:checked').map((i) => Number(i.value));
  if (!diameters.length) errors.push({ field: 'diameters_mm', problem: 'choose at least one diameter' });
  const ejectorBoxes = $$('input[name="ejector_ids"]');
  const ejectors = ejectorBoxes.filter((i) => i.checked).map((i) => Number(i.value));
  if (!ejectors.length) errors.push({ field: 'ejector_ids', problem: 'choose at least one ejector' });
  const body = {
    part_id: state.part.id, cup_counts: counts, diameters_mm: diameters,
    process_time_s: number('process_time_s'),
    robustness_samples: number('robustness_samples', { integer: true }),
    pressure_grid: {
      target_mbar: { start: number('pressure_grid.target_mbar.start'), stop: number('pressure_grid.target_mbar.stop'), step: number('pressure_grid.target_mbar.step') },
      minimum_mbar: { start: number('pressure_grid.minimum_mbar.start'), stop: number('pressure_grid.minimum_mbar.stop'), step: number('pressure_grid.minimum_mbar.step') },
    },
  };
  const roughness = number('roughness_rz_um', { optional: true });
  if (roughness !== undefined) body.roughness_rz_um = roughness;
  // every ejector ticked: name none, so a result also goes stale when an ejector is added
  if (ejectors.length < ejectorBoxes.length) body.ejector_ids = ejectors;
  if ($('input[name="mode"]:checked').value === 'reference') {
    body.reference = { cup_count: number('reference.cup_count', { integer: true }), diameter_mm: number('reference.diameter_mm'),
                       target_mbar: number('reference.target_mbar') };
  } else {
    const load = { load_case: form.elements['load.load_case'].value };
    for (const name of ['mass_kg', 'acceleration_m_s2', 'safety_factor']) {
      const value = number(`load.${name}`, { optional: true });
      if (value !== undefined) load[name] = value;
    }
    body.load = load;
  }
  return { body, errors };
}

async function submitTask() {
  const form = $('#task-form');
  clearProblems(form);
  const { body, errors } = taskRequest(form);
  if (errors.length) {
    showProblem(form, new ApiError(422, { status: 422, title: 'Check the input', errors }))?.focus?.();
    return;
  }
  const button = $('#run-button');
  button.disabled = true;
  try {
    const job = await api('/v1/dimensionings', { method: 'POST', json: body, key: true });
    followJob(job);
  } catch (err) {
    showProblem(form, err)?.focus?.();
  } finally {
    button.disabled = false;
  }
}

// ---------- 4. the job ----------

const STAGE_SHARE = { geometry: [0, 0.05], placement: [0.05, 0.9], grid: [0.9, 0.97], report: [0.97, 1] };

function progressOf(event) {
  const [from, to] = STAGE_SHARE[event.stage] || [0, 0];
  const within = event.stage === 'placement' && event.total ? event.done / event.total : 0;
  return event.status === 'succeeded' ? 1 : from + (to - from) * within;
}

export function followJob(job) {
  state.job = job;
  state.result = null;
  state.grids.clear();
  if (state.events) state.events.close();
  $('#step-job').hidden = false;
  $('#step-result').hidden = true;
  $('#job-id').textContent = job.id;
  hideBox($('#job-problem'));
  const bar = $('#job-progress');
  const label = $('#job-progress-label');
  const message = $('#job-message');
  bar.value = 0;
  label.textContent = job.status === 'queued' ? 'Queued, waiting for a worker…' : 'Running…';
  reveal($('#step-job'));
  if (job.status === 'succeeded' || job.status === 'failed') { finished(job.status, job.error); return; }
  const source = new EventSource(`/v1/dimensionings/${job.id}/events`);
  state.events = source;
  const update = (e) => {
    const event = JSON.parse(e.data);
    bar.value = progressOf(event);
    label.textContent = event.status === 'queued' ? 'Queued, waiting for a worker…'
      : `${event.stage ? event.stage[0].toUpperCase() + event.stage.slice(1) : 'Running'}: ${Math.round(bar.value * 100)} %`;
    message.textContent = event.message;
    return event;
  };
  source.addEventListener('progress', update);
  source.addEventListener('end', (e) => {
    const event = update(e);
    source.close();
    finished(event.status, event.error);
  });
  source.onerror = () => {
    // EventSource reconnects by itself; when it gave up, poll the job instead
    if (source.readyState === EventSource.CLOSED) poll(job.id);
  };
}

async function poll(id) {
  try {
    const job = await api(`/v1/dimensionings/${id}?view=summary`);
    if (job.status === 'succeeded' || job.status === 'failed') finished(job.status, job.error);
    else setTimeout(() => poll(id), 2000);
  } catch (err) {
    showBoxProblem($('#job-problem'), err);
  }
}

async function finished(status, error) {
  const label = $('#job-progress-label');
  if (status === 'failed') {
    label.textContent = 'The dimensioning failed.';
    const box = $('#job-problem');
    box.hidden = false;
    box.textContent = `It stopped with: ${error || 'no reason given'}. Change the task and run it again.`;
    return;
  }
  $('#job-progress').value = 1;
  label.textContent = 'Done.';
  await showResult(state.job.id);
}

// ---------- 5. the result ----------

export async function showResult(id) {
  let job;
  try {
    job = await api(`/v1/dimensionings/${id}?view=summary`);
  } catch (err) {
    showBoxProblem($('#job-problem'), err);
    return;
  }
  state.job = job;
  state.result = job.result;
  state.grids.clear();
  $('#step-job').hidden = false;
  $('#job-id').textContent = job.id;
  if (!state.part || state.part.id !== job.part_id) {
    try {
      const part = await api(`/v1/parts/${job.part_id}`);
      state.part = part;
    } catch (e) { /* the job's part may have been deleted: the result still shows */ }
  }
  const section = $('#step-result');
  section.hidden = false;
  const stale = $('#result-stale');
  stale.hidden = !job.stale;
  if (job.stale) {
    stale.replaceChildren(el('strong', {}, 'This result is stale: '), (job.stale_reasons || []).join('; ') || 'the data it used changed',
      ' ', el('button', { type: 'button', onclick: recalculate }, 'Recalculate'));
  }
  const result = job.result;
  renderBest(result);
  $('#result-warnings').replaceChildren(...(result.warnings || []).map((w) => el('li', {}, w)));
  renderTable(result);
  const select = $('#heat-config');
  select.replaceChildren(...result.configurations.map((c, k) => el('option', { value: k }, configLabel(c))));
  const best = bestIndex(result);
  select.value = String(best);
  await showGrid(best);
  renderDownloads(job);
  layoutTab('2d');
  reveal(section);
  $('#h-result').setAttribute('tabindex', '-1');
  document.body.dataset.result = 'shown';
}

async function recalculate() {
  try {
    const id = state.job.id;
    const rec = await api('/v1/recalculations', { method: 'POST', json: { scope: 'stale', job_ids: [id] }, key: true });
    $('#result-stale').replaceChildren(rec.job_ids.length ? 'Recalculating this result…' : 'This result is current: nothing to recalculate.');
    const wait = async () => {
      const r = await api(`/v1/recalculations/${rec.id}`);
      if (r.status === 'succeeded' || r.status === 'failed') await showResult(id);
      else setTimeout(wait, 2000);
    };
    wait();
  } catch (err) {
    showBoxProblem($('#result-stale'), err);
  }
}

function ejectorName(id) {
  const e = state.ejectors.find((x) => x.id === id);
  return e ? e.name : `ejector ${id}`;
}

function configLabel(c) {
  const hose = c.hose_inner_diameter_mm ? `, hose ${fmt(c.hose_inner_diameter_mm, 1)} mm` : '';
  const air = c.best_cell ? `: ${sig(c.best_cell.air_consumption_l)} l` : ': no feasible cell';
  return `${c.cup_count} × ${fmt(c.diameter_mm)} mm, ${c.ejector_id ? ejectorName(c.ejector_id) : 'not placed'}${hose}${air}`;
}

function bestIndex(result) {
  const b = result.best;
  if (b) {
    const k = result.configurations.findIndex((c) => c.cup_count === b.cup_count && c.gripper_id === b.gripper_id
      && c.ejector_id === b.ejector_id && (c.hose_inner_diameter_mm ?? null) === (b.hose_inner_diameter_mm ?? null));
    if (k >= 0) return k;
  }
  const feasible = result.configurations.findIndex((c) => c.feasible);
  return Math.max(0, feasible);
}

function renderBest(result) {
  const box = $('#best');
  const b = result.best;
  if (!b) {
    box.replaceChildren(el('h4', { id: 'h-best' }, 'No configuration is feasible'),
      el('p', {}, 'None of the configurations holds the part within the pressure ranges; the notes below say why. Try more cups, larger diameters or wider ranges.'));
    return;
  }
  const fact = (term, value, note) => el('div', { class: 'fact' }, el('dt', {}, term), el('dd', {}, value, note ? el('span', { class: 'muted' }, ` ${note}`) : null));
  const savings = result.savings || {};
  const items = [
    fact('Cups', `${b.cup_count} × ${fmt(b.diameter_mm)} mm`, gripperName(b.gripper_id)),
    fact('Ejector', b.ejector_name),
    fact('Δp, switch off at', `${fmt(b.target_mbar)} mbar`),
    fact('Δp_min, switch on at', `${fmt(b.minimum_mbar)} mbar`),
    fact('Ejector on-time', `${sig(b.ejector_on_time_s)} s`, `of ${sig(state.job.request.process_time_s)} s`),
    fact('Air per cycle', `${sig(b.air_consumption_l)} l`, `(on all the time: ${sig(b.continuous_air_consumption_l)} l)`),
    fact('Savings vs the reference', savings.vs_reference_percent === null || savings.vs_reference_percent === undefined ? '–' : `${fmt(savings.vs_reference_percent, 1)} %`),
    fact('Savings vs always on', savings.vs_continuous_percent === null || savings.vs_continuous_percent === undefined ? '–' : `${fmt(savings.vs_continuous_percent, 1)} %`),
  ];
  if (b.pulses !== null && b.pulses !== undefined) items.push(fact('Re-evacuations while holding', fmt(b.pulses)));
  if (b.hose_inner_diameter_mm) items.push(fact('Hoses', `${fmt(b.hose_inner_diameter_mm, 1)} mm inner Ø`, b.hose_pressure_loss_mbar !== null ? `(${sig(b.hose_pressure_loss_mbar, 2)} mbar lost)` : ''));
  if (b.per_year) items.push(fact('A year', `${sig(b.per_year.air_m3)} m³ air`, b.per_year.cost !== null ? `${sig(b.per_year.cost)} ${b.per_year.currency || ''}` : ''));
  box.replaceChildren(el('h4', { id: 'h-best' }, 'The best configuration'), el('dl', { class: 'facts' }, items));
}

function gripperName(id) {
  const g = state.grippers.find((x) => x.id === id);
  return g ? `(${g.name})` : '';
}

// the sortable table of all configurations
const COLUMNS = [
  ['n', (c) => c.cup_count, (v) => fmt(v)],
  ['d, mm', (c) => c.diameter_mm, (v) => fmt(v)],
  ['Ejector', (c) => (c.ejector_id ? ejectorName(c.ejector_id) : ''), (v) => v],
  ['Hose, mm', (c) => c.hose_inner_diameter_mm, (v) => fmt(v, 1)],
  ['Δp, mbar', (c) => c.best_cell?.target_mbar ?? null, (v) => fmt(v)],
  ['Δp_min, mbar', (c) => c.best_cell?.minimum_mbar ?? null, (v) => fmt(v)],
  ['Air per cycle, l', (c) => c.best_cell?.air_consumption_l ?? null, (v) => sig(v)],
  ['On-time, s', (c) => c.best_cell?.ejector_on_time_s ?? null, (v) => sig(v)],
  ['Robust share', (c) => c.robustness?.share ?? null, (v) => (v === null ? '–' : `${fmt(v * 100)} %`)],
  ['Note', (c) => configNote(c), (v) => v],
];
/** Why a configuration has no best cell, in a few words (the full note is in the JSON). */
function configNote(c) {
  if (!c.feasible) return c.reason || 'could not be placed';
  if (c.best_cell) return '';
  const r = c.robustness;
  if (r && r.share_at_any_vacuum !== null && r.min_robustness !== null && r.share_at_any_vacuum < r.min_robustness) {
    return `not robust: ${fmt(r.share_at_any_vacuum * 100)} % of the perturbed layouts hold, ${fmt(r.min_robustness * 100)} % asked`;
  }
  return 'no feasible cell (see its map)';
}

let sortBy = { column: 6, ascending: true };

function renderTable(result) {
  const table = $('#config-table');
  const rows = result.configurations.map((c, k) => ({ c, k }));
  const [, key] = COLUMNS[sortBy.column];
  rows.sort((a, b) => {
    const x = key(a.c);
    const y = key(b.c);
    if (x === y) return a.k - b.k;
    if (x === null || x === '') return 1;     // the empty last, whichever the direction
    if (y === null || y === '') return -1;
    return (x < y ? -1 : 1) * (sortBy.ascending ? 1 : -1);
  });
  const best = bestIndex(result);
  const head = el('tr', {}, el('th', { scope: 'col' }, el('span', { class: 'visually-hidden' }, 'Show')),
    COLUMNS.map(([name], i) => el('th', { scope: 'col', 'aria-sort': i === sortBy.column ? (sortBy.ascending ? 'ascending' : 'descending') : 'none' },
      el('button', { type: 'button', class: 'sort', onclick: () => { sortBy = { column: i, ascending: sortBy.column === i ? !sortBy.ascending : true }; renderTable(result); } },
        name, el('span', { 'aria-hidden': 'true' }, i === sortBy.column ? (sortBy.ascending ? ' ▲' : ' ▼') : '')))));
  const body = rows.map(({ c, k }) => el('tr', { class: k === best ? 'best-row' : null, dataset: { index: k } },
    el('td', {}, el('button', { type: 'button', class: 'link', 'aria-label': `Show the heat map of ${configLabel(c)}`, onclick: () => { $('#heat-config').value = String(k); showGrid(k); reveal($('#h-heat')); } }, k === best ? '★ map' : 'map')),
    COLUMNS.map(([, key, show]) => el('td', {}, show(key(c))))));
  table.replaceChildren(el('caption', { class: 'visually-hidden' }, 'All configurations, each at its best cell'), el('thead', {}, head), el('tbody', {}, body));
}

async function showGrid(index) {
  const c = state.result.configurations[index];
  const tip = $('#heat-tip');
  if (!c.feasible) {
    tip.textContent = `This configuration could not be placed: ${c.reason || 'no reason given'}.`;
    return;
  }
  let grid = state.grids.get(index);
  if (!grid) {
    tip.textContent = 'Loading the grid…';
    try {
      grid = await api(`/v1/dimensionings/${state.job.id}/configurations/${index}/grid`);
    } catch (err) {
      showBoxProblem(tip, err);
      return;
    }
    state.grids.set(index, grid);
  }
  state.heat.show(grid, c.best_cell);
  $('#heatmap').dataset.index = index;
}

function renderDownloads(job) {
  const base = `/v1/dimensionings/${job.id}`;
  const link = (href, text, file) => el('li', {}, el('a', { href, download: file }, text));
  const layouts = job.result.best ? [  // no feasible configuration: no layout (the service answers 409)
    link(`${base}/layout.glb`, 'Layout for CAD (GLB)', `gripdb-${job.id}-layout.glb`),
    link(`${base}/layout.stl`, 'Layout for CAD (STL)', `gripdb-${job.id}-layout.stl`)] : [];
  $('#downloads').replaceChildren(
    link(`${base}/report.svg`, 'Report (SVG)', `gripdb-${job.id}-report.svg`),
    link(`${base}/report.png`, 'Report (PNG)', `gripdb-${job.id}-report.png`),
    ...layouts,
    link(base, 'Result with all grids (JSON)', `gripdb-${job.id}.json`));
}

async function layoutTab(which) {
  const two = which === '2d';
  $('#tab-2d').setAttribute('aria-selected', String(two));
  $('#tab-3d').setAttribute('aria-selected', String(!two));
  $('#tab-2d').tabIndex = two ? 0 : -1;
  $('#tab-3d').tabIndex = two ? -1 : 0;
  $('#layout-2d').hidden = !two;
  $('#layout-3d').hidden = two;
  const id = state.job.id;
  if (two) {
    if ($('#layout-2d').dataset.job !== id) {
      $('#layout-2d').dataset.job = id;
      await showPicture($('#layout-2d'), `/v1/dimensionings/${id}/report.svg`,
        'Report: the cups on the part, the air per cycle over the pressures and the configurations ranked', api);
    }
    return;
  }
  const viewer = $('#viewer');
  if (viewer.dataset.job === id) return;
  if (!state.result.best) {
    if (state.viewer) { state.viewer.dispose(); state.viewer = null; }
    viewer.replaceChildren();
    viewer.dataset.state = 'none';
    $('#viewer-status').textContent = 'No configuration is feasible, so there is no cup layout to show.';
    return;
  }
  viewer.dataset.job = id;
  viewer.dataset.state = 'loading';
  const status = $('#viewer-status');
  status.textContent = 'Loading the 3-D view…';
  try {
    const { showLayout } = await import('./viewer3d.js');
    if (state.viewer) state.viewer.dispose();
    state.viewer = await showLayout(viewer, `/v1/dimensionings/${id}/layout.glb`);
    status.textContent = `The part and ${state.result.best ? state.result.best.cup_count : 'the'} cups: ${state.viewer.meshes} meshes, ${fmt(state.viewer.triangles)} triangles.`;
    viewer.dataset.state = 'loaded';
    viewer.dataset.meshes = state.viewer.meshes;
  } catch (err) {
    viewer.dataset.state = 'failed';
    delete viewer.dataset.job;
    status.textContent = `The 3-D view could not be shown: ${err.message}. The 2-D report and the GLB download still work.`;
  }
}
