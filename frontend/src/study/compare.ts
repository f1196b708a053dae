// Best cost so far against trial number for up to five studies on one plot: a colour per study, the marker's
// shape for the outcome (a circle walked, a triangle fell), and a legend row per study below it, its name whole.

import type { Trial } from "../api";
import { scoredTrials as scored } from "./plotData";
import { MUTED, WALKED } from "./palette";
import { costDomain, frame, marker, path, s, tickText } from "./svgplot";

export interface History { studyId: number; name: string; colour: string; trials: Trial[] }

/** This study's colour first, then the others' (distinct for colour-blind readers too: blue, orange, green,
 * purple, brown). */
export const COMPARE_COLOURS = [WALKED, "#d35400", "#1e8449", "#7d3c98", "#7b5e2a"];
export const MAX_COMPARED = COMPARE_COLOURS.length;
const ROW = 16;

export function historyComparison(histories: History[]): SVGSVGElement {
  const all = histories.flatMap((hs) => scored(hs.trials));
  const n = Math.max(2, ...all.map((t) => t.number));
  const rows = histories.length + 1; // a row per study, then the outcome markers
  const height = 260 + rows * ROW;
  const f = frame(480, height, { domain: [1, n], label: "trial" }, { domain: costDomain(all.map((t) => t.cost!)), label: "cost", log: true },
    `best cost so far: ${histories.map((hs) => hs.name).join(" against ")}`, { l: 46, r: 10, t: 10, b: 38 + rows * ROW });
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
  const key = s("g", { "font-size": 11, fill: "#1f2933", class: "compare-legend" });
  const top = height - rows * ROW - 2;
  histories.forEach((hs, i) => {
    const y = top + i * ROW;
    const falls = scored(hs.trials).filter((t) => t.fell).length;
    key.append(s("line", { x1: f.left, x2: f.left + 18, y1: y, y2: y, stroke: hs.colour, "stroke-width": 2 }),
      s("text", { x: f.left + 24, y: y + 4, class: "legend-name", "data-study": hs.studyId },
        `${hs.name} (study ${hs.studyId}): ${scored(hs.trials).length} scored, ${falls} fell`));
  });
  const y = top + histories.length * ROW;
  key.append(marker(false, f.left + 5, y, { size: 3.5, color: MUTED, key: true }), s("text", { x: f.left + 13, y: y + 4 }, "walked"),
    marker(true, f.left + 65, y, { size: 3.5, color: MUTED, key: true }), s("text", { x: f.left + 73, y: y + 4 }, "fell"));
  f.svg.append(key);
  return f.svg;
}
