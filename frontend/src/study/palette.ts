// The colours every plot of the study page uses (all drawn with svgplot.ts) and the server's report:
// a walked trial is blue and a circle, a fall red and a triangle, in every chart (backend/dogbo/studies/report.py
// repeats the four first colours for its page, which has no script).

export const WALKED = "#2471a3";
export const FELL = "#c0392b";
export const INK = "#1d2329";
export const MUTED = "#66707a";
/** The best predicted or observed cost, drawn beside the walked/fell marks. */
export const BEST = "#1e8449";
/** The grid's own points, under the trials: the same hues, faint. */
export const GRID_WALKED = "rgba(36,113,163,0.35)";
export const GRID_FELL = "rgba(192,57,43,0.35)";
/** A cost from good to bad (low to high). */
export const COST_STOPS: [number, number, number][] = [[39, 174, 96], [241, 196, 15], [192, 57, 43]];
export const COST_SCALE = COST_STOPS.map(([r, g, b]) => `rgb(${r},${g},${b})`);
