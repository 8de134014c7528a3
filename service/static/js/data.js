// The data tables: browse, filter, edit with If-Match (a 412 explained, the current values
// offered), CSV export and import.

import { api, getWithETag } from './api.js';
import { $, $$, el, clearProblems, showProblem, showBoxProblem, hideBox } from './ui.js';

const HIDDEN_COLUMNS = new Set(['created_at', 'updated_at', 'curve']);
let schema = null;           // the OpenAPI document: the PATCH body of each table says what can be edited
let rows = [];
let editing = null;          // {table, id, etag, row}

export function initData() {
  $('#data-table').addEventListener('change', loadTable);
  $('#data-filter').addEventListener('input', renderRows);
  $('#data-import-file').addEventListener('change', importCsv);
  $('#edit-form').addEventListener('submit', (e) => { e.preventDefault(); save(false); });
  $('#edit-cancel').addEventListener('click', () => $('#edit-dialog').close());
}

const table = () => $('#data-table').value;

export async function loadTable() {
  const box = $('#data-problem');
  hideBox(box);
  $('#data-export').href = `/v1/${table()}?format=csv`;
  $('#data-export').setAttribute('download', `${table()}.csv`);
  try {
    schema ||= await api('/openapi.json');
    const page = await api(`/v1/${table()}?limit=1000`);
    rows = page.items;
    $('#data-count').textContent = `${page.total} row(s)${page.total > rows.length ? `, the first ${rows.length} shown (export the CSV for all)` : ''}.`;
  } catch (err) {
    showBoxProblem(box, err);
    rows = [];
  }
  renderRows();
}

function columns() {
  const names = new Set();
  for (const r of rows) for (const k of Object.keys(r)) if (!HIDDEN_COLUMNS.has(k)) names.add(k);
  return [...names];
}

function cell(value) {
  if (value === null || value === undefined) return '';
  if (typeof value === 'object') return JSON.stringify(value);
  return String(value);
}

function renderRows() {
  const filter = $('#data-filter').value.trim().toLowerCase();
  const cols = columns();
  const shown = rows.filter((r) => !filter || cols.some((c) => cell(r[c]).toLowerCase().includes(filter)));
  const editable = patchFields(table()).length > 0;
  const head = el('tr', {}, editable ? el('th', { scope: 'col' }, el('span', { class: 'visually-hidden' }, 'Edit')) : null,
    cols.map((c) => el('th', { scope: 'col' }, c.replace(/_/g, ' '))));
  const body = shown.map((r) => el('tr', { dataset: { id: r.id } },
    editable ? el('td', {}, el('button', { type: 'button', onclick: () => edit(r.id), 'aria-label': `Edit row ${r.id}${r.name ? ` (${r.name})` : ''}` }, 'Edit')) : null,
    cols.map((c) => el('td', { class: c === 'source' || c === 'notes' || c === 'description' ? 'long' : null, title: c === 'source' || c === 'notes' ? cell(r[c]) : null }, cell(r[c])))));
  $('#data-grid').replaceChildren(el('caption', { class: 'visually-hidden' }, `Rows of ${table()}`),
    el('thead', {}, head), el('tbody', {}, body.length ? body : el('tr', {}, el('td', { colspan: cols.length + 1 }, filter ? 'No row matches the filter.' : 'No rows.'))));
}

/** [[name, json schema]] of the fields the table's PATCH takes. */
function patchFields(name) {
  const op = schema?.paths?.[`/v1/${name}/{row_id}`]?.patch;
  const ref = op?.requestBody?.content?.['application/json']?.schema?.$ref;
  if (!ref) return [];
  const body = schema.components.schemas[ref.split('/').pop()];
  return Object.entries(body.properties || {});
}

function kindOf(prop) {
  const types = (prop.anyOf || [prop]).map((p) => p.type).filter((t) => t && t !== 'null');
  if (types.includes('number') || types.includes('integer')) return 'number';
  if (types.includes('boolean')) return 'boolean';
  return 'text';
}

async function edit(id) {
  const box = $('#data-problem');
  hideBox(box);
  let got;
  try {
    got = await getWithETag(`/v1/${table()}/${id}`);
  } catch (err) {
    showBoxProblem(box, err);
    return;
  }
  editing = { table: table(), id, etag: got.etag, row: got.row };
  fillForm(got.row);
  $('#edit-conflict').hidden = true;
  $('#h-edit').textContent = `Edit ${table()} row ${id} (version ${got.row.version})`;
  $('#edit-dialog').showModal();
}

function fillForm(row) {
  const form = $('#edit-form');
  clearProblems(form);
  $('#edit-fields').replaceChildren(...patchFields(editing.table).map(([name, prop]) => {
    const id = `edit-${name}`;
    const value = row[name];
    const kind = kindOf(prop);
    const enumValues = (prop.anyOf || [prop]).flatMap((p) => p.enum || (p.const !== undefined ? [p.const] : []));
    let input;
    if (kind === 'boolean') {
      input = el('select', { id, name }, ['', 'true', 'false'].map((v) => el('option', { value: v, selected: String(value ?? '') === v }, v || '(none)')));
    } else if (enumValues.length) {
      input = el('select', { id, name }, [...(value === null ? [''] : []), ...enumValues].map((v) => el('option', { value: v, selected: v === value }, v || '(none)')));
    } else {
      input = el(name === 'source' || name === 'notes' || name === 'description' ? 'textarea' : 'input',
        { id, name, inputmode: kind === 'number' ? 'decimal' : null, rows: 3, autocomplete: 'off' });
      input.value = value === null || value === undefined ? '' : String(value);
    }
    return el('div', { class: `field${input.tagName === 'TEXTAREA' ? ' wide' : ''}` },
      el('label', { for: id }, name.replace(/_/g, ' ')), input, el('p', { class: 'field-problem', 'data-field': name, hidden: true }));
  }));
}

/** The changed fields only (a PATCH), typed by the schema. */
function changes() {
  const out = {};
  for (const [name, prop] of patchFields(editing.table)) {
    const input = $('#edit-form').elements[name];
    const text = input.value.trim();
    const kind = kindOf(prop);
    let value = text === '' ? null : text;
    if (value !== null && kind === 'number') value = Number(text.replace(',', '.'));
    if (value !== null && kind === 'boolean') value = text === 'true';
    if (kind === 'text' && text !== '' && input.tagName === 'TEXTAREA') value = input.value;
    const before = editing.row[name] ?? null;
    if (value !== before && !(Number.isNaN(value))) out[name] = value;
    if (Number.isNaN(value)) out[name] = text;      // the service explains what is not a number
  }
  return out;
}

async function save(overwrite) {
  const form = $('#edit-form');
  clearProblems(form);
  const body = changes();
  if (!Object.keys(body).length) { $('#edit-dialog').close(); return; }
  try {
    const response = await api(`/v1/${editing.table}/${editing.id}`, { method: 'PATCH', json: body, key: true, ifMatch: editing.etag, raw: true });
    const row = await response.json();
    $('#edit-dialog').close();
    await loadTable();
    $('#data-message').textContent = `Saved row ${row.id}: now version ${row.version}.${overwrite ? ' Your values replaced the other change.' : ''}`;
  } catch (err) {
    if (err.status === 412) { await conflict(body); return; }
    showProblem(form, err)?.focus?.();
  }
}

/** A 412: someone changed the row since it was read. Show their values beside ours and offer
 *  both ways out: take the current values, or save ours over them (with the current ETag). */
async function conflict(mine) {
  let current;
  try {
    current = await getWithETag(`/v1/${editing.table}/${editing.id}`);
  } catch (err) {
    showProblem($('#edit-form'), err);
    return;
  }
  const box = $('#edit-conflict');
  const names = [...new Set([...Object.keys(mine), ...patchFields(editing.table).map(([n]) => n)
    .filter((n) => cellOf(current.row[n]) !== cellOf(editing.row[n]))])];
  box.hidden = false;
  box.replaceChildren(
    el('p', {}, el('strong', {}, 'Someone changed this row while you were editing it. '),
      `You opened version ${editing.row.version}; the table now has version ${current.row.version}. Nothing was saved.`),
    el('table', {}, el('caption', {}, 'Their values and yours'),
      el('thead', {}, el('tr', {}, el('th', { scope: 'col' }, 'Field'), el('th', { scope: 'col' }, 'You opened'),
        el('th', { scope: 'col' }, 'Now in the table'), el('th', { scope: 'col' }, 'Yours'))),
      el('tbody', {}, names.map((n) => el('tr', {}, el('th', { scope: 'row' }, n.replace(/_/g, ' ')), el('td', {}, cellOf(editing.row[n])),
        el('td', { class: 'current-value' }, cellOf(current.row[n])), el('td', {}, n in mine ? cellOf(mine[n]) : cellOf(editing.row[n])))))),
    el('div', { class: 'row' },
      el('button', { type: 'button', id: 'conflict-take', onclick: () => {
        editing = { ...editing, etag: current.etag, row: current.row };
        fillForm(current.row);
        box.hidden = true;
        $('#h-edit').textContent = `Edit ${editing.table} row ${editing.id} (version ${current.row.version})`;
        $$('#edit-fields input, #edit-fields select, #edit-fields textarea')[0]?.focus();
      } }, 'Take the current values'),
      el('button', { type: 'button', id: 'conflict-overwrite', onclick: () => {
        // keep my edits, against the current version
        editing = { ...editing, etag: current.etag, row: current.row };
        const form = $('#edit-form');
        for (const [n, v] of Object.entries(mine)) if (form.elements[n]) form.elements[n].value = v === null ? '' : String(v);
        box.hidden = true;
        save(true);
      } }, 'Save mine over them')));
  $('#conflict-take').focus();
}

function cellOf(v) {
  return v === null || v === undefined ? '(none)' : String(v);
}

async function importCsv() {
  const input = $('#data-import-file');
  const file = input.files[0];
  if (!file) return;
  const box = $('#data-problem');
  hideBox(box);
  const mode = $('#data-import-mode').value;
  $('#data-message').textContent = `Importing ${file.name}…`;
  try {
    const result = await api(`/v1/${table()}:import?mode=${mode}`, { method: 'POST', body: file, key: true, headers: { 'Content-Type': 'text/csv' } });
    await loadTable();
    $('#data-message').textContent = `Imported ${file.name}: ${summary(result)}`;
  } catch (err) {
    $('#data-message').textContent = '';
    showBoxProblem(box, err);
    box.prepend(`${file.name} was not imported (nothing changed). `);
  } finally {
    input.value = '';
  }
}

function summary(result) {
  if (!result || typeof result !== 'object') return 'done.';
  const parts = Object.entries(result).filter(([k, v]) => typeof v === 'number' && k !== 'dataset_version').map(([k, v]) => `${v} ${k.replace(/_/g, ' ')}`);
  return parts.length ? `${parts.join(', ')}.` : 'done.';
}
