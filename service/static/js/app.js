// The configurator's entry: the three views (#configure, #jobs, #data), the API key dialog and
// the page's last line of defence (an unexpected error is a sentence, never a blank page).

import { setKeyPrompt, storedKey, onKeyChange, forgetKey } from './api.js';
import { $, $$ } from './ui.js';
import { initFlow, followJob, showResult } from './flow.js';
import { initJobs, loadJobs } from './jobs.js';
import { initData, loadTable } from './data.js';

function reportUnexpected(message) {
  const box = $('#global-problem');
  box.hidden = false;
  box.textContent = `Something went wrong in the page: ${message}. Reload the page to start again; your stored parts and jobs are kept by the service.`;
}
window.addEventListener('error', (e) => {
  // the browser's note that a resize observer's layout changed again in the same frame: harmless
  if (/ResizeObserver loop/.test(e.message || '')) return;
  reportUnexpected(e.message || 'an error');
});
window.addEventListener('unhandledrejection', (e) => reportUnexpected((e.reason && e.reason.message) || String(e.reason)));

function askKey() {
  const dialog = $('#key-dialog');
  const input = $('#key-input');
  input.value = '';
  const slot = $('.field-problem', dialog);
  slot.hidden = true;
  return new Promise((resolve) => {
    const done = (value) => {
      dialog.removeEventListener('close', onClose);
      $('#key-form').removeEventListener('submit', onSubmit);
      $('#key-cancel').removeEventListener('click', onCancel);
      resolve(value);
    };
    const onSubmit = (e) => {
      e.preventDefault();
      const key = input.value.trim();
      if (key.length < 16) {
        slot.hidden = false;
        slot.textContent = 'A key has at least 16 characters.';
        input.setAttribute('aria-invalid', 'true');
        return;
      }
      done(key);
      dialog.close();
    };
    const onCancel = () => { dialog.close(); };
    const onClose = () => done(null);
    $('#key-form').addEventListener('submit', onSubmit);
    $('#key-cancel').addEventListener('click', onCancel);
    dialog.addEventListener('close', onClose);
    dialog.showModal();
    input.focus();
  });
}

function keyState(key) {
  $('#key-status').textContent = key ? 'API key given for this tab' : 'No API key given';
  $('#key-change').textContent = key ? 'Forget key' : 'Enter key';
}

const LOADERS = { jobs: loadJobs, data: loadTable };

function showView(name) {
  if (!['configure', 'jobs', 'data'].includes(name)) name = 'configure';
  for (const panel of $$('[data-view-panel]')) panel.hidden = panel.dataset.viewPanel !== name;
  for (const link of $$('nav [data-view]')) {
    if (link.dataset.view === name) link.setAttribute('aria-current', 'page');
    else link.removeAttribute('aria-current');
  }
  if (LOADERS[name]) LOADERS[name]();
}

async function main() {
  setKeyPrompt(askKey);
  onKeyChange(keyState);
  keyState(storedKey());
  $('#key-change').addEventListener('click', async () => {
    if (storedKey()) forgetKey();
    else {
      const key = await askKey();
      if (key) { sessionStorage.setItem('gripdb.apiKey', key); keyState(key); }
    }
  });
  window.addEventListener('hashchange', () => showView(location.hash.slice(1)));
  initJobs(async (job) => {
    location.hash = '#configure';
    if (job.status === 'succeeded') await showResult(job.id);
    else followJob(job);
  });
  initData();
  showView(location.hash.slice(1));
  await initFlow();
  document.body.dataset.ready = 'true';
  performance.mark('gripdb-ready');
}

main().catch((e) => reportUnexpected(e.message || String(e)));
