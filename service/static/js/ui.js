// DOM helpers, number formatting and the display of problem documents next to their fields.

export const $ = (selector, root = document) => root.querySelector(selector);
export const $$ = (selector, root = document) => Array.from(root.querySelectorAll(selector));

/** el('td', {class: 'num'}, 'text', child, …): attributes starting with "on" are listeners. */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (name.startsWith('on')) node.addEventListener(name.slice(2), value);
    else if (name === 'dataset') Object.assign(node.dataset, value);
    else node.setAttribute(name, value === true ? '' : value);
  }
  for (const child of children.flat()) {
    if (child === undefined || child === null || child === false) continue;
    node.append(child instanceof Node ? child : String(child));
  }
  return node;
}

/** A number in plain notation with `digits` decimals, or an en dash for none. */
export function fmt(value, digits = 0) {
  if (value === null || value === undefined || Number.isNaN(value)) return '–';
  return Number(value).toLocaleString('en-GB', { minimumFractionDigits: digits, maximumFractionDigits: digits });
}

/** A number with 3 significant digits (air, times), for values spanning decades. */
export function sig(value, digits = 3) {
  if (value === null || value === undefined) return '–';
  if (value === 0) return '0';
  return Number(Number(value).toPrecision(digits)).toLocaleString('en-GB', { maximumSignificantDigits: digits });
}

// ---- problems, in plain words ----

const FIELD_WORDS = {
  file: 'the file', name: 'the name', units: 'the units', mass_kg: 'the mass', roughness_rz_um: 'the roughness',
  center_of_mass_mm: 'the centre of mass', grip_side: 'the grip side', cup_counts: 'the cup counts',
  diameters_mm: 'the diameters', ejector_ids: 'the ejectors', process_time_s: 'the process time',
  robustness_samples: 'the robustness samples', 'X-API-Key': 'the API key', 'If-Match': 'the row\'s version',
};

function limitWords(limit) {
  if (limit === null || limit === undefined) return '';
  if (typeof limit !== 'object') return `limit ${limit}`;
  const words = { ge: 'at least', gt: 'more than', le: 'at most', lt: 'less than', max_length: 'at most', min_length: 'at least' };
  return Object.entries(limit).map(([k, v]) => `${words[k] || k.replace(/_/g, ' ')} ${typeof v === 'object' ? JSON.stringify(v) : v}`).join(', ');
}

const CODED = {
  greater_than_equal: (l) => `must be at least ${l.ge}`, greater_than: (l) => `must be more than ${l.gt}`,
  less_than_equal: (l) => `must be at most ${l.le}`, less_than: (l) => `must be less than ${l.lt}`,
  missing: () => 'is required', float_parsing: () => 'must be a number', int_parsing: () => 'must be a whole number',
  float_type: () => 'must be a number', int_type: () => 'must be a whole number', int_from_float: () => 'must be a whole number',
  too_short: (l) => `needs at least ${l.min_length ?? 1} value(s)`, too_long: (l) => `takes at most ${l.max_length} value(s)`,
  extra_forbidden: () => 'is not a field this form takes',
};

const PYDANTIC_WORDS = [
  [/^Input should be a valid integer/, () => 'must be a whole number'],
  [/^Input should be a valid number/, () => 'must be a number'],
  [/^Input should be greater than or equal to (\S+)$/, (v) => `must be at least ${v}`],
  [/^Input should be less than or equal to (\S+)$/, (v) => `must be at most ${v}`],
  [/^Input should be greater than (\S+)$/, (v) => `must be more than ${v}`],
  [/^Input should be less than (\S+)$/, (v) => `must be less than ${v}`],
  [/^Field required$/, () => 'is required'],
];

/** One error entry of a problem ({field|row,column, value, problem, limit, code}) in words:
 *  {verb: "must be at least 1"} for the validation codes, which read after the field's name,
 *  or {statement: the service's own sentence}. */
function entryWords(error) {
  const limit = error.limit && typeof error.limit === 'object' ? error.limit : {};
  const coded = CODED[error.code] || (error.problem === 'missing' ? CODED.missing : null);
  const given = error.value !== undefined && error.value !== null && typeof error.value !== 'object' ? String(error.value) : null;
  if (coded) return { verb: coded(limit) + (given !== null ? ` (you gave ${given})` : '') };
  // pydantic's sentences where the entry has no code (CSV cells): the same plain words
  const said = String(error.problem || '');
  for (const [pattern, words] of PYDANTIC_WORDS) {
    const m = said.match(pattern);
    if (m) return { verb: words(m[1]) + (given !== null ? ` (you gave ${given})` : '') };
  }
  let text = error.problem || error.detail || 'is not accepted';
  const l = limitWords(error.limit);
  if (l && !Object.values(limit).some((v) => text.includes(String(v)))) text += ` (${l})`;
  if (given !== null && !text.includes(given)) text += ` (you gave ${given})`;
  return { statement: text };
}

/** The entry as one sentence, with the field's name when it is not shown next to the field. */
export function errorWords(error, withField = true) {
  const words = entryWords(error);
  if (error.row !== undefined) {
    return `Row ${error.row}${error.column ? `, column ${error.column}` : ''}: ${words.verb || words.statement}.`;
  }
  const name = capital(fieldWords((error.field || '').replace(/^(body|form|query)\./, '')) || 'this');
  if (words.verb) return `${withField ? name : 'This'} ${words.verb}.`;
  return withField && error.field ? `${name}: ${words.statement}.` : `${capital(words.statement)}.`;
}

/** The name of a field as a person reads it ("reference.target_mbar" → "reference target mbar"). */
export function fieldWords(field) {
  if (!field) return '';
  const bare = field.replace(/^(body|form|query|path)\./, '');
  if (FIELD_WORDS[bare]) return FIELD_WORDS[bare];
  const indexed = bare.match(/^(.*)\.(\d+)$/);      // cup_counts.0: the first of the cup counts
  if (indexed) return `${fieldWords(indexed[1])} #${Number(indexed[2]) + 1}`;
  return bare.replace(/[._]/g, ' ');
}

export function clearProblems(root) {
  for (const p of $$('.field-problem, .form-problem', root)) { p.hidden = true; p.textContent = ''; }
  for (const i of $$('[aria-invalid]', root)) { i.removeAttribute('aria-invalid'); i.removeAttribute('aria-describedby'); }
}

let problemIds = 0;

/** Shows an ApiError (or any Error) inside `root`: each error entry next to the field it names
 *  (the element [data-field] whose name is the longest prefix of the entry's field), the rest and
 *  the detail in the root's .form-problem (or `fallback`). Returns the first element shown. */
export function showProblem(root, err, fallback) {
  clearProblems(root);
  const problem = err && err.problem ? err.problem : { detail: (err && err.message) || 'Something went wrong.', errors: [] };
  const leftover = [];
  let first = null;
  for (const entry of problem.errors || []) {
    const field = (entry.field || '').replace(/^(body|form|query)\./, '');
    const slot = bestSlot(root, field);
    // the name is left out next to the field itself only when the entry names exactly that field
    const named = slot && slot.dataset.field !== field;
    const sentence = errorWords(entry, !slot || named);
    if (slot) {
      slot.hidden = false;
      slot.textContent = slot.textContent ? `${slot.textContent} ${sentence}` : sentence;
      slot.id ||= `problem-${++problemIds}`;
      const input = slot.parentElement.querySelector('input, select, textarea');
      if (input) { input.setAttribute('aria-invalid', 'true'); input.setAttribute('aria-describedby', slot.id); }
      first ||= input || slot;
    } else {
      leftover.push(sentence);
    }
  }
  const box = $('.form-problem', root) || fallback;
  if (box) {
    box.hidden = false;
    // a validation problem's detail only lists the raw field names: the entries say it better
    const detail = /^Invalid request: /.test(problem.detail || '') ? '' : problem.detail || '';
    const sentence = detail && !/[.!?]$/.test(detail) ? `${detail}.` : detail;
    box.replaceChildren(el('strong', {}, plainTitle(problem)), ' ', sentence);
    if (leftover.length) box.append(el('ul', {}, leftover.map((s) => el('li', {}, s))));
    else if ((problem.errors || []).length) box.append(' See the marked field(s).');
    first ||= box;
  }
  return first;
}

function bestSlot(root, field) {
  let best = null;
  let bestLength = -1;
  for (const slot of $$('.field-problem[data-field]', root)) {
    const name = slot.dataset.field;
    if ((field === name || field.startsWith(name + '.')) && name.length > bestLength) { best = slot; bestLength = name.length; }
  }
  return best;
}

function capital(s) {
  return s ? s[0].toUpperCase() + s.slice(1) : s;
}

/** The problem's title in plain words. */
export function plainTitle(problem) {
  const status = problem.status;
  if (status === 422) return 'Please check the input.';
  if (status === 401) return 'The API key is needed.';
  if (status === 403) return 'The API key was refused.';
  if (status === 409) return problem.title ? `${problem.title}.` : 'Conflict.';
  if (status === 412) return 'Someone changed this row meanwhile.';
  if (status === 413) return 'Too large.';
  if (status === 429) return 'Too many requests at once; wait a moment and try again.';
  if (status >= 500) return 'The service had a problem.';
  return problem.title ? `${problem.title}.` : 'That did not work.';
}

/** A problem in a plain box (no form): title, detail and the entries. */
export function showBoxProblem(box, err) {
  const problem = err && err.problem ? err.problem : { detail: (err && err.message) || 'Something went wrong.', errors: [] };
  box.hidden = false;
  // a detail that only repeats the entries (the validation's field list, a CSV's first error) is left out
  const repeats = (problem.errors || []).length && /^(Invalid request: |CSV row )/.test(problem.detail || '');
  box.replaceChildren(el('strong', {}, plainTitle(problem)), ' ', repeats ? '' : problem.detail || '');
  const entries = (problem.errors || []).map((e) => el('li', {}, errorWords(e)));
  if (entries.length) box.append(el('ul', {}, entries));
}

export function hideBox(box) {
  box.hidden = true;
  box.textContent = '';
}

/** Shows an image answer (SVG or PNG) of `url` in `box` as an <img>, or the problem. */
export async function showPicture(box, url, alt, api) {
  box.setAttribute('aria-busy', 'true');
  try {
    const response = await api(url, { raw: true, key: 'if-given', headers: { Accept: 'image/svg+xml, image/png, application/problem+json' } });
    const blob = await response.blob();
    const img = el('img', { src: URL.createObjectURL(blob), alt });
    await new Promise((resolve) => { img.onload = resolve; img.onerror = resolve; });
    box.replaceChildren(img);
    return { img, stale: response.headers.get('Gripdb-Stale') };
  } catch (err) {
    const p = el('p', { class: 'problem', role: 'alert' });
    showBoxProblem(p, err);
    box.replaceChildren(p);
    return null;
  } finally {
    box.removeAttribute('aria-busy');
  }
}

/** Scrolls `node` into view: smoothly, unless the user asked for reduced motion. */
export function reveal(node, block = 'start') {
  const reduce = window.matchMedia('(prefers-reduced-motion: reduce)').matches;
  node.scrollIntoView({ behavior: reduce ? 'auto' : 'smooth', block });
}
