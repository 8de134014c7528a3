// Past jobs with their staleness; the stale ones can be recalculated.

import { api } from './api.js';
import { $, el, fmt, showBoxProblem, hideBox } from './ui.js';

let openJob = () => {};

export function initJobs(open) {
  openJob = open;
  $('#jobs-refresh').addEventListener('click', loadJobs);
  $('#jobs-filter').addEventListener('change', loadJobs);
  $('#jobs-recalc').addEventListener('click', () => recalculate(null));
}

export async function loadJobs() {
  const box = $('#jobs-problem');
  hideBox(box);
  const stale = $('#jobs-filter').value;
  let page;
  try {
    page = await api(`/v1/dimensionings?sort=-created_at&limit=100${stale ? `&stale=${stale}` : ''}`);
  } catch (err) {
    showBoxProblem(box, err);
    return;
  }
  $('#jobs-message').textContent = `${page.total} job(s)${page.total > page.items.length ? `, the newest ${page.items.length} shown` : ''}.`;
  const head = el('tr', {}, ['Created', 'Part', 'Task', 'Status', 'Result', ''].map((h) => el('th', { scope: 'col' }, h)));
  const rows = page.items.map((job) => {
    const r = job.request;
    const task = `n ${r.cup_counts.join(', ')}; d ${(r.diameters_mm || []).map((d) => fmt(d)).join(', ') || `grippers ${(r.gripper_ids || []).join(', ')}`} mm`;
    const staleness = job.stale === null || job.stale === undefined ? 'no result'
      : job.stale ? el('span', { class: 'stale' }, 'stale: ', (job.stale_reasons || []).join('; ')) : 'current';
    return el('tr', { dataset: { job: job.id } },
      el('td', {}, new Date(job.created_at).toLocaleString('en-GB')),
      el('td', {}, String(job.part_id)), el('td', {}, task),
      el('td', {}, job.status + (job.status === 'running' ? ` (${job.progress.done}/${job.progress.total})` : '')),
      el('td', {}, staleness),
      el('td', {}, el('button', { type: 'button', onclick: () => openJob(job), 'aria-label': `Open the job of ${new Date(job.created_at).toLocaleString('en-GB')}` }, 'Open'),
        job.stale ? el('button', { type: 'button', class: 'recalc-one', onclick: () => recalculate([job.id]),
          'aria-label': `Recalculate the job of ${new Date(job.created_at).toLocaleString('en-GB')}` }, 'Recalculate') : ''));
  });
  $('#jobs-table').replaceChildren(el('caption', { class: 'visually-hidden' }, 'Past dimensioning jobs, newest first'),
    el('thead', {}, head), el('tbody', {}, rows.length ? rows : el('tr', {}, el('td', { colspan: 6 }, 'No jobs yet.'))));
}

// jobIds: the one job of a row's button, or null for every stale result
async function recalculate(jobIds) {
  const box = $('#jobs-problem');
  hideBox(box);
  const message = $('#jobs-message');
  try {
    const json = jobIds ? { scope: 'stale', job_ids: jobIds } : { scope: 'stale' };
    const rec = await api('/v1/recalculations', { method: 'POST', json, key: true });
    if (!rec.job_ids.length) { message.textContent = 'No result is stale: nothing to recalculate.'; return; }
    message.textContent = `Recalculating ${rec.job_ids.length} stale result(s)…`;
    const wait = async () => {
      const r = await api(`/v1/recalculations/${rec.id}`);
      message.textContent = `Recalculating: ${r.done} of ${r.total} done.`;
      if (r.status === 'succeeded' || r.status === 'failed') {
        await loadJobs();
        message.textContent = `Recalculation ${r.status}: ${r.done} of ${r.total} result(s).`;
      } else setTimeout(wait, 2000);
    };
    wait();
  } catch (err) {
    showBoxProblem(box, err);
  }
}
