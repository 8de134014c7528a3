// The (Δp, Δp_min) grid of one configuration as a heat map on a canvas (the paper's Fig. 11):
// feasible cells coloured by the air per cycle C (viridis, as the report figure), infeasible
// cells in the greys of the report (gripdb/reports/colours.py) by reason. Hover, or the arrow
// keys on the focused canvas, give a cell's values or the reason it is infeasible.

import { el, sig, fmt } from './ui.js';

// the greys and words of gripdb/reports/colours.py INADMISSIBLE_STYLES
export const REASONS = {
  minimum_not_below_target: ['#f5f5f5', 'no hysteresis: Δp_min is not below Δp'],
  above_ejector_max: ['#8c8c8c', 'Δp is above the ejector\'s maximum vacuum'],
  target_not_reached_in_process_time: ['#bebebe', 'Δp is not reached within the process time'],
  below_required_minimum: ['#dedede', 'the part is not held: Δp_min is below the required vacuum Δp_req'],
  leak_exceeds_suction: ['#7d7d7d', 'the leakage exceeds the ejector\'s suction'],
  hysteresis_below_minimum: ['#cdcdcd', 'the hysteresis is below the valve\'s minimum'],
  switching_too_frequent: ['#a5a5a5', 'the valve would switch more often than it may'],
};

// matplotlib's viridis at 9 stops, interpolated linearly
const VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
                 [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];

function viridis(t) {
  const x = Math.min(1, Math.max(0, t)) * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(x));
  const f = x - i;
  const c = VIRIDIS[i].map((v, k) => Math.round(v + f * (VIRIDIS[i + 1][k] - v)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

const MARGIN = { left: 62, right: 12, top: 12, bottom: 44 };

export class HeatMap {
  constructor(canvas, tip, legend) {
    this.canvas = canvas;
    this.tip = tip;
    this.legend = legend;
    this.grid = null;
    this.cursor = null;
    canvas.tabIndex = 0;
    canvas.addEventListener('mousemove', (e) => this.hover(e));
    canvas.addEventListener('mouseleave', () => { this.cursor = null; this.draw(); });
    canvas.addEventListener('keydown', (e) => this.key(e));
    canvas.addEventListener('focus', () => { if (!this.cursor && this.grid) { this.cursor = this.best || [0, 0]; this.describe(); this.draw(); } });
    new ResizeObserver(() => this.draw()).observe(canvas.parentElement);
  }

  /** grid: the API's ConfigurationGrid; best: its best_cell or null */
  show(grid, best) {
    this.grid = grid;
    const values = grid.air_consumption_l.flat().filter((v, k) => v !== null && grid.feasible.flat()[k]);
    this.cMin = values.length ? Math.min(...values) : 0;
    this.cMax = values.length ? Math.max(...values) : 1;
    this.best = null;
    if (best) {
      const i = grid.target_mbar.indexOf(best.target_mbar);
      const j = grid.minimum_mbar.indexOf(best.minimum_mbar);
      if (i >= 0 && j >= 0) this.best = [i, j];
    }
    this.cursor = null;
    this.tip.textContent = values.length
      ? 'Point at a cell (or focus the map and use the arrow keys) for its values.'
      : 'No cell of this configuration is feasible; point at a cell for the reason.';
    this.drawLegend();
    this.draw();
  }

  geometry() {
    const width = this.canvas.parentElement.clientWidth;
    const height = Math.max(260, Math.min(440, Math.round(width * 0.58)));
    return { width, height, w: width - MARGIN.left - MARGIN.right, h: height - MARGIN.top - MARGIN.bottom };
  }

  draw() {
    if (!this.grid) return;
    const { width, height, w, h } = this.geometry();
    const ratio = window.devicePixelRatio || 1;
    this.canvas.style.width = `${width}px`;
    this.canvas.style.height = `${height}px`;
    this.canvas.width = Math.round(width * ratio);
    this.canvas.height = Math.round(height * ratio);
    const g = this.canvas.getContext('2d');
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    g.fillStyle = '#fff';
    g.fillRect(0, 0, width, height);
    const { target_mbar: xs, minimum_mbar: ys } = this.grid;
    const cw = w / xs.length;
    const ch = h / ys.length;
    for (let i = 0; i < xs.length; i++) {
      for (let j = 0; j < ys.length; j++) {
        const feasible = this.grid.feasible[i][j];
        const c = this.grid.air_consumption_l[i][j];
        g.fillStyle = feasible && c !== null
          ? viridis(this.cMax > this.cMin ? (c - this.cMin) / (this.cMax - this.cMin) : 0)
          : (REASONS[this.grid.reason[i][j]] || ['#ebebeb'])[0];
        // Δp_min upwards: row j from the bottom
        g.fillRect(MARGIN.left + i * cw, MARGIN.top + h - (j + 1) * ch, Math.ceil(cw), Math.ceil(ch));
      }
    }
    const mark = (cell, colour, widthPx) => {
      if (!cell) return;
      g.strokeStyle = colour;
      g.lineWidth = widthPx;
      g.strokeRect(MARGIN.left + cell[0] * cw - 1, MARGIN.top + h - (cell[1] + 1) * ch - 1, cw + 2, ch + 2);
    };
    mark(this.best, '#d00000', 2.5);
    mark(this.cursor, '#000', 1.5);
    // axes, ticks every ~100 mbar
    g.strokeStyle = '#333';
    g.lineWidth = 1;
    g.strokeRect(MARGIN.left, MARGIN.top, w, h);
    g.fillStyle = '#222';
    g.font = '12px system-ui, sans-serif';
    g.textAlign = 'center';
    // ticks at round pressures (multiples of 10, 20, 50, 100 … mbar), about one per 60 px
    const ticks = (values, px) => {
      const range = values[values.length - 1] - values[0] || 1;
      const step = [10, 20, 25, 50, 100, 200, 250, 500, 1000].find((t) => range / t <= Math.max(2, px / 60)) || 1000;
      return values.map((v, k) => [v, k]).filter(([v]) => Math.abs(v / step - Math.round(v / step)) < 1e-6);
    };
    for (const [v, i] of ticks(xs, w)) g.fillText(fmt(v), MARGIN.left + (i + 0.5) * cw, MARGIN.top + h + 15);
    g.fillText('Δp, target vacuum (mbar)', MARGIN.left + w / 2, height - 8);
    g.textAlign = 'right';
    for (const [v, j] of ticks(ys, h)) g.fillText(fmt(v), MARGIN.left - 6, MARGIN.top + h - (j + 0.5) * ch + 4);
    g.save();
    g.translate(14, MARGIN.top + h / 2);
    g.rotate(-Math.PI / 2);
    g.textAlign = 'center';
    g.fillText('Δp_min, switch-on vacuum (mbar)', 0, 0);
    g.restore();
  }

  drawLegend() {
    const present = new Set(this.grid.reason.flat());
    const items = [];
    if (this.cMax >= this.cMin && present.has('ok')) {
      const bar = el('span', { class: 'bar', style: `background: linear-gradient(to right, ${[0, 0.25, 0.5, 0.75, 1].map(viridis).join(', ')})` });
      items.push(el('li', {}, `${sig(this.cMin)} l`, bar, `${sig(this.cMax)} l air per cycle`));
    }
    items.push(el('li', {}, el('span', { class: 'swatch best-swatch' }), 'the chosen cell'));
    for (const [reason, [colour, words]] of Object.entries(REASONS)) {
      if (present.has(reason)) items.push(el('li', {}, el('span', { class: 'swatch', style: `background:${colour}` }), words));
    }
    this.legend.replaceChildren(el('ul', {}, items));
  }

  cellAt(event) {
    const rect = this.canvas.getBoundingClientRect();
    const { w, h } = this.geometry();
    const x = event.clientX - rect.left - MARGIN.left;
    const y = event.clientY - rect.top - MARGIN.top;
    if (x < 0 || y < 0 || x >= w || y >= h) return null;
    return [Math.floor(x / (w / this.grid.target_mbar.length)), Math.floor((h - y) / (h / this.grid.minimum_mbar.length))];
  }

  hover(event) {
    if (!this.grid) return;
    const cell = this.cellAt(event);
    if (!cell) return;
    this.cursor = cell;
    this.describe();
    this.draw();
  }

  key(event) {
    if (!this.grid || !this.cursor) return;
    const moves = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
    const move = moves[event.key];
    if (!move) return;
    event.preventDefault();
    const i = Math.min(this.grid.target_mbar.length - 1, Math.max(0, this.cursor[0] + move[0]));
    const j = Math.min(this.grid.minimum_mbar.length - 1, Math.max(0, this.cursor[1] + move[1]));
    this.cursor = [i, j];
    this.describe();
    this.draw();
  }

  /** The cursor cell in words, into the tip (a live region). */
  describe() {
    const [i, j] = this.cursor;
    const g = this.grid;
    const where = `Δp ${fmt(g.target_mbar[i])} mbar, Δp_min ${fmt(g.minimum_mbar[j])} mbar`;
    const reason = g.reason[i][j];
    if (g.feasible[i][j]) {
      const best = this.best && this.best[0] === i && this.best[1] === j ? ' (the chosen cell)' : '';
      this.tip.textContent = `${where}${best}: air ${sig(g.air_consumption_l[i][j])} l per cycle, ejector on ${sig(g.ejector_on_time_s[i][j])} s.`;
    } else {
      this.tip.textContent = `${where}: not feasible, ${(REASONS[reason] || [null, reason.replace(/_/g, ' ')])[1]}.`;
    }
    this.tip.dataset.cell = `${i},${j}`;
  }
}
