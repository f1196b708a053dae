// The optimizer's state: best cost so far (falls marked), phi against cost over the grid with the trials
// overlaid (paper Fig. 4), parallel coordinates of the trials, and phi_sim against phi_hw (the mismatch).
// Drawn with the study page's one plotting kit (svgplot.ts): the same markers, palette and downloads as the
// model's plots.

import type { GridPoints, Study, Trial } from "../api";
import { h } from "../ui";
import { DiagnosticsPanel } from "./diagnostics";
import { downloadButtons } from "./download";
import { BEST, GRID_FELL, GRID_WALKED, INK, MUTED } from "./palette";
import { bestCostLabel, bestSoFar, defaultParallelAxes, gridPhiCost, mismatch, outcomes, scoredTrials, trialPhiCost } from "./plotData";
import { type Frame, costColour, costDomain, frame, legend, marker, outcomeLegend, path, s, scale, tickText } from "./svgplot";

const W = 480, H = 280;
const PHI_BINS = 48, COST_BINS = 30; // the grid under the trials, binned: 100,000 points are not 100,000 marks

const trialTitle = (t: Trial) => `trial ${t.number}: cost ${tickText(t.cost!)} (${t.fell ? "fell" : "walked"})`;

export function historyPlot(done: Trial[]): SVGSVGElement {
  const n = Math.max(2, ...done.map((t) => t.number));
  const f = frame(W, H, { domain: [1, n], label: "trial" }, { domain: costDomain(done.map((t) => t.cost!)), label: "cost", log: true },
    "best cost so far");
  const steps: [number, number][] = [];
  for (const [number, best] of bestSoFar(done)) {
    if (steps.length) steps.push([f.x(number), steps[steps.length - 1][1]]);
    steps.push([f.x(number), f.y(best)]);
  }
  if (steps.length) steps.push([f.x(n), steps[steps.length - 1][1]]);
  f.plot.append(s("path", { d: path(steps), fill: "none", stroke: INK, "stroke-width": 1.5, class: "best" }));
  for (const t of done) f.plot.append(marker(Boolean(t.fell), f.x(t.number), f.y(t.cost!), { title: trialTitle(t), trial: t.number }));
  legend(f, [{ label: "best so far", draw: (x, y) => s("line", { x1: x - 5, x2: x + 5, y1: y, y2: y, stroke: INK, "stroke-width": 1.5 }) }, ...outcomeLegend]);
  return f.svg;
}

/** The grid's points as cells of phi against log cost, each the colour of what most of its points did (walked or
 * fell) and the more opaque the more points it holds; the trials on top. */
export function phiCostPlot(grid: GridPoints | null, done: Trial[]): SVGSVGElement {
  const points = grid ? gridPhiCost(grid) : { walked: [], fell: [] };
  const trials = trialPhiCost(done);
  const phis = [...points.walked, ...points.fell, ...trials].map((p) => p[0]);
  const costs = [...points.walked, ...points.fell, ...trials].map((p) => p[1]);
  const phiDomain: [number, number] = phis.length ? [Math.min(0, ...phis), Math.max(1, ...phis)] : [0, 100];
  const f = frame(W, H, { domain: phiDomain, label: "phi (sim)" }, { domain: costDomain(costs), label: "cost", log: true }, "phi against cost");
  if (grid) f.plot.append(gridCells(f, points.walked, points.fell));
  const byNumber = new Map(done.map((t) => [t.number, t]));
  for (const [phi, cost, number] of trials) {
    const t = byNumber.get(number)!;
    f.plot.append(marker(Boolean(t.fell), f.x(phi), f.y(cost), { size: 5, title: `${trialTitle(t)}; phi ${tickText(phi)} in simulation`, trial: number }));
  }
  const cell = (fill: string) => (x: number, y: number) => s("rect", { x: x - 4, y: y - 4, width: 8, height: 8, fill });
  legend(f, [...(grid ? [{ label: "grid: walked", draw: cell(GRID_WALKED) }, { label: "grid: fell", draw: cell(GRID_FELL) }] : []), ...outcomeLegend]);
  return f.svg;
}

function gridCells(f: Frame, walked: [number, number][], fell: [number, number][]): SVGGElement {
  const cells = new Map<string, { walked: number; fell: number; col: number; row: number }>();
  const bin = (p: [number, number], key: "walked" | "fell") => {
    const col = Math.min(PHI_BINS - 1, Math.max(0, Math.floor(((f.x(p[0]) - f.left) / (f.right - f.left)) * PHI_BINS)));
    const row = Math.min(COST_BINS - 1, Math.max(0, Math.floor(((f.bottom - f.y(p[1])) / (f.bottom - f.top)) * COST_BINS)));
    const id = `${col},${row}`;
    const c = cells.get(id) ?? { walked: 0, fell: 0, col, row };
    c[key]++;
    cells.set(id, c);
  };
  walked.forEach((p) => bin(p, "walked"));
  fell.forEach((p) => bin(p, "fell"));
  const most = Math.max(1, ...[...cells.values()].map((c) => c.walked + c.fell));
  const w = (f.right - f.left) / PHI_BINS, ht = (f.bottom - f.top) / COST_BINS;
  const g = s("g", { class: "grid-cells", "data-points": walked.length + fell.length });
  for (const c of cells.values()) {
    const n = c.walked + c.fell;
    g.append(s("rect", { x: f.left + c.col * w, y: f.bottom - (c.row + 1) * ht, width: w + 0.3, height: ht + 0.3,
      fill: c.walked >= c.fell ? GRID_WALKED : GRID_FELL, "fill-opacity": (0.35 + 0.65 * Math.log1p(n) / Math.log1p(most)).toFixed(2),
      title: `${n} grid points: ${c.walked} walked, ${c.fell} fell in simulation` }));
  }
  return g;
}

/** A line per trial through its parameters (the study's safe box on each axis) and its cost (log); its colour its
 * cost, a fall dashed. */
export function parallelPlot(study: Study, done: Trial[], axes: number[]): SVGSVGElement {
  const dims = [...axes.map((i) => study.parameter_names[i]), "cost"];
  const top = 30, bottom = H - 20, left = 40, right = W - 50;
  const svg = s("svg", { xmlns: "http://www.w3.org/2000/svg", viewBox: `0 0 ${W} ${H}`, width: W, height: H, role: "img", class: "svgplot",
    "font-family": "system-ui, sans-serif", "font-size": 10, "aria-label": `parallel coordinates over ${dims.join(", ")}` });
  svg.append(s("rect", { x: 0, y: 0, width: W, height: H, fill: "#fff" }));
  const xAt = (d: number) => left + (dims.length > 1 ? (d * (right - left)) / (dims.length - 1) : 0);
  const ys = [...axes.map((i) => scale([study.safe_lower[i], study.safe_upper[i]], bottom, top)),
    scale(costDomain(done.map((t) => t.cost!)), bottom, top, true)];
  dims.forEach((name, d) => {
    const x = xAt(d), y = ys[d], [lo, hi] = [y.ticks[0], y.ticks[y.ticks.length - 1]];
    svg.append(s("line", { x1: x, x2: x, y1: top, y2: bottom, stroke: "#aab2bb" }),
      s("text", { x, y: top - 8, "text-anchor": "middle", fill: INK }, name),
      s("text", { x: x + 3, y: bottom + 12, fill: MUTED }, tickText(lo)), s("text", { x: x + 3, y: top + 10, fill: MUTED }, tickText(hi)));
  });
  const lines = s("g", { class: "lines" });
  for (const t of done) {
    const values = [...axes.map((i) => t.params[i]), Math.max(t.cost!, 1e-3)];
    lines.append(s("path", { d: path(values.map((v, d) => [xAt(d), ys[d](v)])), fill: "none", class: `trial ${t.fell ? "fell" : "walked"}`,
      stroke: costColour(Math.min(t.cost!, 100) / 100), "stroke-width": 1.5, "stroke-opacity": 0.75, "stroke-dasharray": t.fell ? "5 3" : null,
      "data-trial": t.number, title: trialTitle(t) }));
  }
  svg.append(lines);
  return svg;
}

export function mismatchPlot(done: Trial[]): SVGSVGElement {
  const { trials, lo, hi } = mismatch(done);
  const f = frame(W, H, { domain: [lo, hi], label: "phi sim" }, { domain: [lo, hi], label: "phi robot" }, "phi simulated against phi on the robot");
  f.plot.append(s("line", { x1: f.x(lo), y1: f.y(lo), x2: f.x(hi), y2: f.y(hi), stroke: MUTED, "stroke-dasharray": "4 3" }));
  for (const [, some, fell] of outcomes(trials)) {
    for (const t of some) {
      f.plot.append(marker(fell, f.x(t.proposal.phi_sim as number), f.y(t.phi_hw_comparable!),
        { title: `${trialTitle(t)}; phi ${tickText(t.proposal.phi_sim as number)} in simulation, ${tickText(t.phi_hw_comparable!)} on the robot`, trial: t.number }));
    }
  }
  legend(f, [...outcomeLegend, { label: "no mismatch", draw: (x, y) => s("line", { x1: x - 5, x2: x + 5, y1: y, y2: y, stroke: MUTED, "stroke-dasharray": "3 2" }) }]);
  return f.svg;
}

/** The per-step speed of a trial's preview (and the robot's, once it ran) against the profile's target. */
export function speedPlot(speeds: number[], targets: number[], robot: number[]): SVGSVGElement {
  const all = [...speeds, ...targets, ...robot].filter((v) => Number.isFinite(v));
  const n = Math.max(2, speeds.length, targets.length, robot.length);
  const f = frame(W, 170, { domain: [1, n], label: "step" }, { domain: [Math.min(0, ...all), Math.max(0.1, ...all) * 1.1], label: "m/s" },
    "per-step speed of the preview against the target", { l: 46, r: 10, t: 22, b: 34 });
  const line = (values: number[], stroke: string, cls: string, dash: string | null = null, stepped = false) => {
    const pts: [number, number][] = [];
    values.forEach((v, i) => {
      if (stepped && i) pts.push([f.x(i + 0.5), f.y(values[i - 1])], [f.x(i + 0.5), f.y(v)]);
      else pts.push([f.x(i + 1), f.y(v)]);
    });
    f.plot.append(s("path", { d: path(pts), fill: "none", stroke, "stroke-width": 1.5, "stroke-dasharray": dash, class: cls, "data-points": values.length }));
  };
  line(speeds, INK, "preview");
  line(targets, MUTED, "target", "4 3", true);
  if (robot.length) line(robot, BEST, "robot");
  const key = (stroke: string, dash: string | null) => (x: number, y: number) => s("line", { x1: x - 5, x2: x + 5, y1: y, y2: y, stroke, "stroke-width": 1.5, "stroke-dasharray": dash });
  legend(f, [{ label: "preview", draw: key(INK, null) }, { label: "target", draw: key(MUTED, "3 2") }, ...(robot.length ? [{ label: "robot", draw: key(BEST, null) }] : [])]);
  return f.svg;
}

export class Plots {
  readonly element: HTMLElement;
  private svgs: Record<string, SVGSVGElement | null> = {};
  // The model's plots (importance, slices, the 2-D map, leave-one-out, the comparison) below these.
  private readonly diagnostics = new DiagnosticsPanel();
  private study: Study | null = null; // the downloads' title and file name

  // The parallel coordinates' parameter axes: the operator's pick, or null for the default (defaultParallelAxes).
  private parallelAxes: number[] | null = null;
  private readonly axesList = h("div", { class: "picker-list" });
  private readonly axesPicker = h("details", { id: "parallel-axes", class: "picker" }, h("summary", {}, "axes"), this.axesList);
  private last: { trials: Trial[]; grid: GridPoints | null } | null = null;

  constructor() {
    const box = (id: string, title: string, ...controls: HTMLElement[]) => h("figure", { class: "plot" },
      h("figcaption", { class: "row spread" }, title, h("span", { class: "row" }, ...controls,
        downloadButtons(() => this.svgs[id] ?? null, id.replace("plot-", ""), title, () => this.study))),
      h("div", { class: "plot-area", id }));
    this.element = h("section", { class: "card plots", id: "plots" },
      box("plot-history", "Best cost so far (falls marked)"), box("plot-phi-cost", "phi against cost: grid and trials"),
      box("plot-parallel", "Trials: parallel coordinates", this.axesPicker), box("plot-mismatch", "phi simulated against phi on the robot"),
      this.diagnostics.element);
  }

  private show(id: string, svg: SVGSVGElement): HTMLElement {
    this.svgs[id] = svg;
    const area = this.element.querySelector<HTMLElement>(`#${id}`)!;
    area.replaceChildren(svg);
    return area;
  }

  update(study: Study, trials: Trial[], grid: GridPoints | null): void {
    this.study = study;
    this.last = { trials, grid };
    this.diagnostics.update(study, trials);
    const done = scoredTrials(trials);
    // What each plot shows, readable without the drawing (for tests and screen readers).
    const history = this.show("plot-history", historyPlot(done));
    history.dataset.points = String(done.length);
    history.setAttribute("aria-label", bestCostLabel(done));
    this.show("plot-phi-cost", phiCostPlot(grid, done));
    const axes = this.parallelAxes ?? defaultParallelAxes(done, study.safe_lower, study.safe_upper);
    this.renderAxesPicker(study, axes);
    const parallel = this.show("plot-parallel", parallelPlot(study, done, axes));
    parallel.dataset.axes = [...axes.map((i) => study.parameter_names[i]), "cost"].join(",");
    this.show("plot-mismatch", mismatchPlot(done));
  }

  /** A checkbox per parameter for the parallel coordinates' axes (at least one stays). */
  private renderAxesPicker(study: Study, axes: number[]): void {
    const open = (this.axesPicker as HTMLDetailsElement).open;
    this.axesList.replaceChildren(...study.parameter_names.map((name, i) => {
      const box = h("input", { type: "checkbox", checked: axes.includes(i), "data-param": name,
        disabled: axes.length === 1 && axes.includes(i) }) as HTMLInputElement;
      box.addEventListener("change", () => {
        this.parallelAxes = (box.checked ? [...axes, i] : axes.filter((j) => j !== i)).sort((a, b) => a - b);
        if (this.study && this.last) this.update(this.study, this.last.trials, this.last.grid);
      });
      return h("label", {}, box, ` ${name}`);
    }));
    this.axesPicker.querySelector("summary")!.textContent = `axes (${axes.length} of ${study.parameter_names.length})`;
    (this.axesPicker as HTMLDetailsElement).open = open;
  }
}
