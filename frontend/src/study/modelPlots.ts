// The model's plots, drawn from GET /studies/{id}/model: parameter importance, a slice per parameter, the 2-D
// map over two parameters, and leave-one-out predictions against the observed costs. Trials are marked by
// outcome (svgplot.marker: a circle walked, a triangle fell).

import type { ModelMap, ParameterSlice, StudyModel, TrialCheck } from "./modelApi";
import { BEST, FELL, INK, MUTED, WALKED } from "./palette";
import { type Axis, costColour, costDomain, frame, legend, marker, outcomeLegend, path, s, tickText } from "./svgplot";

const W = 360;

/** A cost axis on the log(1 + cost) scale (svgplot.scale), from 0 or the lowest value to the highest. */
function costAxis(values: number[], label: string): Axis {
  return { domain: costDomain(values), label, log: true };
}

const trialTitle = (t: TrialCheck) => `trial ${t.number}: cost ${tickText(t.cost)} (${t.fell ? "fell" : "walked"})`;

export function importancePlot(m: StudyModel, top = 12): SVGSVGElement {
  const items = m.importance.slice(0, top);
  const rowH = 20, left = 92, right = W - 48, height = 30 + rowH * items.length;
  const svg = s("svg", { xmlns: "http://www.w3.org/2000/svg", viewBox: `0 0 ${W} ${height}`, width: W, height, role: "img", class: "svgplot",
    "font-family": "system-ui, sans-serif", "font-size": 12, "aria-label": `parameter importance: ${items.map((p) => p.parameter).join(", ")}`,
    "data-first": items[0]?.parameter ?? "" });
  svg.append(s("rect", { x: 0, y: 0, width: W, height, fill: "#fff" }));
  const max = Math.max(0.05, ...items.map((p) => p.first_order));
  items.forEach((p, i) => {
    const y = 8 + i * rowH;
    const w = ((right - left) * p.first_order) / max;
    const ls = p.lengthscale === null ? "" : `, length scale ${tickText(p.lengthscale)}`;
    svg.append(s("text", { x: left - 6, y: y + 12, "text-anchor": "end", fill: INK }, p.parameter),
      s("rect", { x: left, y: y + 2, width: Math.max(1, w), height: rowH - 6, fill: WALKED, "fill-opacity": 0.75, class: "bar", "data-parameter": p.parameter,
        title: `${p.parameter}: ${(100 * p.first_order).toFixed(1)}% of the predicted cost's variance${ls}` }),
      s("text", { x: left + w + 4, y: y + 12, fill: MUTED }, `${(100 * p.first_order).toFixed(0)}%`));
  });
  svg.append(s("text", { x: left, y: height - 6, fill: MUTED, "font-size": 10 },
    `first-order share of the variance; interactions ${(100 * m.interactions).toFixed(0)}%`));
  return svg;
}

export function slicePlot(m: StudyModel, cut: ParameterSlice): SVGSVGElement {
  const centres = cut.edges.slice(0, -1).map((e, i) => (e + cut.edges[i + 1]) / 2);
  const k = cut.index;
  const values = [...cut.lower, ...cut.upper, ...cut.best].filter((v): v is number => v !== null).concat(m.trials.map((t) => t.cost));
  const f = frame(W, 210, { domain: [cut.edges[0], cut.edges[cut.edges.length - 1]], label: cut.parameter }, costAxis(values, "predicted cost"), `slice: ${cut.parameter}`);
  f.svg.setAttribute("data-parameter", cut.parameter);
  const at = (v: (number | null)[]) => v.map((y, i) => (y === null ? null : [f.x(centres[i]), f.y(y)] as [number, number]));
  // The band: mean +/- the bins' average std, one polygon per run of non-empty bins.
  let run: number[] = [];
  const flush = () => {
    if (run.length) {
      const up = run.map((i) => `${f.x(centres[i]).toFixed(1)},${f.y(cut.upper[i]!).toFixed(1)}`);
      const down = [...run].reverse().map((i) => `${f.x(centres[i]).toFixed(1)},${f.y(cut.lower[i]!).toFixed(1)}`);
      f.plot.append(s("polygon", { points: [...up, ...down].join(" "), fill: WALKED, "fill-opacity": 0.15, stroke: "none" }));
    }
    run = [];
  };
  cut.mean.forEach((v, i) => (v === null ? flush() : run.push(i)));
  flush();
  f.plot.append(s("path", { d: path(at(cut.mean)), fill: "none", stroke: WALKED, "stroke-width": 2, class: "mean" }),
    s("path", { d: path(at(cut.best)), fill: "none", stroke: BEST, "stroke-width": 1.5, "stroke-dasharray": "4 3", class: "best" }));
  for (const t of m.trials) f.plot.append(marker(t.fell, f.x(t.params[k]), f.y(t.cost), { title: trialTitle(t), trial: t.number }));
  legend(f, [{ label: "mean ± std", draw: (x, y) => s("rect", { x: x - 4, y: y - 4, width: 8, height: 8, fill: WALKED, "fill-opacity": 0.4 }) },
    { label: "best", draw: (x, y) => s("line", { x1: x - 5, x2: x + 5, y1: y, y2: y, stroke: BEST, "stroke-width": 2, "stroke-dasharray": "3 2" }) },
    ...outcomeLegend]);
  return f.svg;
}

export function contourPlot(m: StudyModel, show: "best" | "mean"): SVGSVGElement {
  const c: ModelMap = m.contour;
  const grid = c[show];
  const xs = c.x_edges, ys = c.y_edges;
  const f = frame(W, 290, { domain: [xs[0], xs[xs.length - 1]], label: c.x }, { domain: [ys[0], ys[ys.length - 1]], label: c.y },
    `${show} predicted cost over ${c.x} and ${c.y}`, { l: 46, r: 10, t: 10, b: 62 });
  f.svg.setAttribute("data-bins", String(grid.length));
  const filled = grid.flat().filter((v): v is number => v !== null);
  const lo = Math.log1p(Math.max(0, Math.min(...filled))), hi = Math.log1p(Math.max(0, Math.max(...filled)));
  const t = (v: number) => (hi > lo ? (Math.log1p(Math.max(0, v)) - lo) / (hi - lo) : 0.5);
  const cells = s("g", { class: "cells" });
  grid.forEach((row, r) => row.forEach((v, q) => {
    const x0 = f.x(xs[q]), x1 = f.x(xs[q + 1]), y0 = f.y(ys[r + 1]), y1 = f.y(ys[r]);
    cells.append(s("rect", { x: x0, y: y0, width: x1 - x0 + 0.3, height: y1 - y0 + 0.3, class: v === null ? "cell empty" : "cell",
      fill: v === null ? "#eceff2" : costColour(t(v)),
      title: v === null ? "no grid point here: nothing to show" : `${show} predicted cost ${tickText(v)} over ${c.count[r][q]} grid points` }));
  }));
  f.plot.append(cells);
  for (const tr of m.trials) f.plot.append(marker(tr.fell, f.x(tr.params[c.x_index]), f.y(tr.params[c.y_index]), { title: trialTitle(tr), trial: tr.number, color: tr.fell ? FELL : INK }));
  // The colour key under the axis label.
  const keyY = 290 - 20, keyX = f.left, keyW = f.right - f.left - 150;
  for (let i = 0; i < 20; i++) f.svg.append(s("rect", { x: keyX + (keyW * i) / 20, y: keyY, width: keyW / 20 + 0.5, height: 8, fill: costColour(i / 19) }));
  f.svg.append(s("text", { x: keyX, y: keyY - 2, fill: MUTED, "font-size": 9 }, filled.length ? tickText(Math.max(0, Math.min(...filled))) : ""),
    s("text", { x: keyX + keyW, y: keyY - 2, fill: MUTED, "font-size": 9, "text-anchor": "end" }, filled.length ? tickText(Math.max(...filled)) : ""),
    s("rect", { x: keyX + keyW + 10, y: keyY, width: 8, height: 8, fill: "#eceff2", stroke: "#aab2bb" }),
    s("text", { x: keyX + keyW + 22, y: keyY + 8, fill: MUTED, "font-size": 9 }, "no grid point"));
  legend(f, [{ label: "walked", draw: (x, y) => marker(false, x, y, { size: 3.5, color: INK, key: true }) }, outcomeLegend[1]]);
  return f.svg;
}

export function looPlot(m: StudyModel): SVGSVGElement {
  const values = m.trials.flatMap((t) => [t.cost, t.loo_lower, t.loo_upper, t.loo_mean]);
  const axis = costAxis(values, "");
  const f = frame(W, 260, { ...axis, label: "observed cost" }, { ...axis, label: "predicted without it (LOO)" }, "predicted against observed cost");
  const [lo, hi] = axis.domain;
  f.plot.append(s("line", { x1: f.x(lo), y1: f.y(lo), x2: f.x(hi), y2: f.y(hi), stroke: MUTED, "stroke-dasharray": "4 3" }));
  for (const t of m.trials) {
    const x = f.x(t.cost);
    f.plot.append(s("line", { x1: x, x2: x, y1: f.y(t.loo_lower), y2: f.y(t.loo_upper), stroke: t.fell ? FELL : WALKED, "stroke-opacity": 0.5, "stroke-width": 1.5 }),
      marker(t.fell, x, f.y(t.loo_mean), { title: `${trialTitle(t)}; predicted ${tickText(t.loo_mean)} without it`, trial: t.number }));
  }
  legend(f, [...outcomeLegend, { label: "exact", draw: (x, y) => s("line", { x1: x - 5, x2: x + 5, y1: y, y2: y, stroke: MUTED, "stroke-dasharray": "3 2" }) }]);
  return f.svg;
}
