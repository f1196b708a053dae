// Best cost so far against trial number for several studies on one plot: a colour per study, the marker's
// shape for the outcome (a circle walked, a triangle fell).

import type { Trial } from "../api";
import { scoredTrials as scored } from "./plotData";
import { frame, legend, marker, path, s, tickText } from "./svgplot";

export interface History { studyId: number; name: string; colour: string; trials: Trial[] }

export const COMPARE_COLOURS = ["#2471a3", "#d35400"];

export function historyComparison(histories: History[]): SVGSVGElement {
  const all = histories.flatMap((hs) => scored(hs.trials));
  const costs = all.map((t) => t.cost!);
  const lo = costs.length ? Math.max(0, Math.min(...costs)) : 0, hi = costs.length ? Math.max(...costs) : 100;
  const n = Math.max(2, ...all.map((t) => t.number));
  const f = frame(360, 250, { domain: [1, n], label: "trial" }, { domain: [lo < 1 ? 0 : lo / 1.2, hi * 1.15 + 0.1], label: "cost", log: true },
    `best cost so far: ${histories.map((hs) => hs.name).join(" against ")}`);
  f.svg.setAttribute("data-studies", String(histories.length));
  for (const hs of histories) {
    const done = scored(hs.trials);
    let best = Infinity;
    const steps: [number, number][] = [];
    for (const t of done.filter((d) => !d.excluded)) { // an excluded trial is never the best
      if (steps.length) steps.push([f.x(t.number), f.y(best)]);
      best = Math.min(best, t.cost!);
      steps.push([f.x(t.number), f.y(best)]);
    }
    if (steps.length) steps.push([f.x(n), steps[steps.length - 1][1]]);
    f.plot.append(s("path", { d: path(steps), fill: "none", stroke: hs.colour, "stroke-width": 2, class: "series", "data-study": hs.studyId, "data-points": done.length }));
    for (const t of done) {
      f.plot.append(marker(Boolean(t.fell), f.x(t.number), f.y(t.cost!), { color: hs.colour, size: 3.5, trial: t.number,
        title: `${hs.name}, trial ${t.number}: cost ${tickText(t.cost!)} (${t.fell ? "fell" : "walked"})` }));
    }
  }
  legend(f, [
    ...histories.map((hs) => ({ label: hs.name.length > 14 ? `${hs.name.slice(0, 13)}…` : hs.name,
      draw: (x: number, y: number) => s("line", { x1: x - 5, x2: x + 5, y1: y, y2: y, stroke: hs.colour, "stroke-width": 2 }) })),
    { label: "walked", draw: (x: number, y: number) => marker(false, x, y, { size: 3, color: "#66707a", key: true }) },
    { label: "fell", draw: (x: number, y: number) => marker(true, x, y, { size: 3, color: "#66707a", key: true }) },
  ]);
  return f.svg;
}
