// A small kit for hand-drawn SVG plots: scales with round ticks (linear or log), a framed plot area with axes
// and labels, and the trial markers every plot shares (a walked trial is a circle, a fall a triangle).
// Styles are attributes, not CSS classes, so that a downloaded SVG or PNG looks as on the page.

import { COST_STOPS, FELL, INK, MUTED, WALKED } from "./palette";

const NS = "http://www.w3.org/2000/svg";
export const FONT = "system-ui, -apple-system, Segoe UI, sans-serif";

type Attrs = Record<string, string | number | null | undefined>;

/** An SVG element; `title` in attrs becomes a <title> child (a tooltip). */
export function s<K extends keyof SVGElementTagNameMap>(tag: K, attrs: Attrs = {}, ...children: (SVGElement | string)[]): SVGElementTagNameMap[K] {
  const el = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined) continue;
    if (k === "title") { const t = document.createElementNS(NS, "title"); t.textContent = String(v); el.append(t); } else el.setAttribute(k, String(v));
  }
  for (const c of children) el.append(c);
  return el;
}

export interface Scale {
  (v: number): number;
  ticks: number[];
  log: boolean;
}

function roundStep(span: number, count: number): number {
  const raw = span / Math.max(1, count);
  const mag = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 2.5, 5, 10].map((m) => m * mag).find((st) => st >= raw) ?? 10 * mag;
}

/** A linear scale from `domain` onto [r0, r1]; or, with `log`, a cost scale: position by
 * log(1 + max(v, 0)), so that 0 has a place, falls (about 100) and walkers (about 1) both show, and a model's
 * prediction below 0 sits at 0. */
export function scale(domain: [number, number], r0: number, r1: number, log = false, count = 5): Scale {
  let [lo, hi] = domain;
  let ticks: number[];
  let f: (v: number) => number;
  if (log) {
    lo = Math.max(0, lo);
    hi = Math.max(hi, lo + 0.5);
    const a = Math.log1p(lo), b = Math.log1p(hi);
    const steps = [0, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000];
    ticks = steps.filter((t) => t >= lo - 1e-9 && t <= hi + 1e-9);
    if (ticks.length > 7) ticks = ticks.filter((t) => t === 0 || Math.abs(Math.log10(t) - Math.round(Math.log10(t))) < 1e-9);
    f = (v) => r0 + ((Math.log1p(Math.max(v, 0)) - a) / (b - a)) * (r1 - r0);
  } else {
    if (!(hi > lo)) { const pad = Math.abs(lo) * 0.1 || 1; lo -= pad; hi += pad; }
    // The domain as given (a safe box's edges are the plot's), with round ticks inside it.
    const st = roundStep(hi - lo, count);
    ticks = [];
    for (let t = Math.ceil(lo / st - 1e-9) * st; t <= hi + st * 1e-6; t += st) ticks.push(Math.abs(t) < st * 1e-9 ? 0 : t);
    f = (v) => r0 + ((v - lo) / (hi - lo)) * (r1 - r0);
  }
  const sc = f as Scale;
  sc.ticks = ticks;
  sc.log = log;
  return sc;
}

/** A cost axis's domain on the log(1 + cost) scale: from 0 (or a little under the lowest value, when that is over 1)
 * to a little over the highest; [0, 100] without a finite value. */
export function costDomain(values: number[]): [number, number] {
  const v = values.filter((x) => Number.isFinite(x));
  if (!v.length) return [0, 100];
  const lo = Math.max(0, Math.min(...v)), hi = Math.max(...v);
  return [lo < 1 ? 0 : lo / 1.2, hi * 1.15 + 0.1];
}

export function tickText(v: number): string {
  const a = Math.abs(v);
  if (a === 0) return "0";
  if (a >= 10000 || a < 0.01) return v.toExponential(0);
  if (a >= 100) return v.toFixed(0);
  return String(Number(v.toPrecision(3)));
}

export interface Axis { domain: [number, number]; label: string; log?: boolean }

export interface Frame {
  svg: SVGSVGElement;
  x: Scale;
  y: Scale;
  plot: SVGGElement; // drawn inside the axes, clipped to them
  left: number; right: number; top: number; bottom: number;
}

let clipCount = 0;

/** An SVG of `width` x `height` (it scales to its container's width) with framed axes. */
export function frame(width: number, height: number, xAxis: Axis, yAxis: Axis, name: string, margin = { l: 46, r: 10, t: 10, b: 38 }): Frame {
  const left = margin.l, right = width - margin.r, top = margin.t, bottom = height - margin.b;
  const x = scale(xAxis.domain, left, right, xAxis.log);
  const y = scale(yAxis.domain, bottom, top, yAxis.log);
  const svg = s("svg", { xmlns: NS, viewBox: `0 0 ${width} ${height}`, width, height, role: "img", "aria-label": name,
    "font-family": FONT, "font-size": 12, class: "svgplot" });
  svg.append(s("rect", { x: 0, y: 0, width, height, fill: "#fff" }));
  const axes = s("g", { stroke: "#d9dde2", "stroke-width": 1 });
  for (const t of x.ticks) {
    axes.append(s("line", { x1: x(t), x2: x(t), y1: top, y2: bottom }));
    svg.append(s("text", { x: x(t), y: bottom + 14, "text-anchor": "middle", fill: MUTED }, tickText(t)));
  }
  for (const t of y.ticks) {
    axes.append(s("line", { x1: left, x2: right, y1: y(t), y2: y(t) }));
    svg.append(s("text", { x: left - 4, y: y(t) + 4, "text-anchor": "end", fill: MUTED }, tickText(t)));
  }
  axes.append(s("rect", { x: left, y: top, width: right - left, height: bottom - top, fill: "none", stroke: "#aab2bb" }));
  const id = `clip-${++clipCount}`;
  svg.append(s("defs", {}, s("clipPath", { id }, s("rect", { x: left, y: top, width: right - left, height: bottom - top }))), axes);
  svg.append(s("text", { x: (left + right) / 2, y: height - 6, "text-anchor": "middle", fill: INK }, xAxis.label));
  svg.append(s("text", { x: 12, y: (top + bottom) / 2, "text-anchor": "middle", fill: INK, transform: `rotate(-90 12 ${(top + bottom) / 2})` }, yAxis.label));
  const plot = s("g", { "clip-path": `url(#${id})` });
  svg.append(plot);
  return { svg, x, y, plot, left, right, top, bottom };
}

/** A trial's marker: a circle if it walked, a triangle if it fell (`color` defaults to the outcome's). */
export function marker(fell: boolean, cx: number, cy: number, opts: { color?: string; size?: number; title?: string; trial?: number; key?: boolean } = {}): SVGElement {
  const r = opts.size ?? 4.5;
  const color = opts.color ?? (fell ? FELL : WALKED);
  const common = { class: `${opts.key ? "key" : "trial"} ${fell ? "fell" : "walked"}`, "data-trial": opts.trial, fill: color, "fill-opacity": fell ? 0.85 : 0.8,
    stroke: "#fff", "stroke-width": 1, title: opts.title };
  if (!fell) return s("circle", { cx, cy, r, ...common });
  const h = r * 1.25;
  return s("path", { d: `M${cx},${cy - h} L${cx + h},${cy + h * 0.8} L${cx - h},${cy + h * 0.8} Z`, ...common });
}

/** A row of legend entries at the top right of the frame. */
export function legend(f: Frame, items: { label: string; draw: (x: number, y: number) => SVGElement }[]): void {
  let x = f.right - 6;
  const g = s("g", { "font-size": 10, fill: INK });
  for (const item of [...items].reverse()) {
    const w = item.label.length * 5.6 + 16;
    x -= w;
    g.append(item.draw(x + 5, f.top + 9), s("text", { x: x + 13, y: f.top + 12 }, item.label));
  }
  g.prepend(s("rect", { x: x - 2, y: f.top + 1, width: f.right - x - 2, height: 16, fill: "#fff", "fill-opacity": 0.85 }));
  f.svg.append(g);
}

export const outcomeLegend = [
  { label: "walked", draw: (x: number, y: number) => marker(false, x, y, { size: 3.5, key: true }) },
  { label: "fell", draw: (x: number, y: number) => marker(true, x, y, { size: 3.5, key: true }) },
];

/** A polyline through the points, breaking at nulls. */
export function path(points: ([number, number] | null)[]): string {
  let d = "", pen = false;
  for (const p of points) {
    if (!p) { pen = false; continue; }
    d += `${pen ? "L" : "M"}${p[0].toFixed(1)},${p[1].toFixed(1)}`;
    pen = true;
  }
  return d;
}

/** Colour of a value in [0, 1]: green (low cost, good) through yellow to red. */
export function costColour(t: number): string {
  const stops = COST_STOPS;
  const u = Math.min(1, Math.max(0, t)) * (stops.length - 1);
  const i = Math.min(stops.length - 2, Math.floor(u));
  const f = u - i;
  const c = stops[i].map((v, k) => Math.round(v + (stops[i + 1][k] - v) * f));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}
