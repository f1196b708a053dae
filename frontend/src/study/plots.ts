// The optimizer's state: best cost so far (falls marked), phi against cost over the grid with the trials
// overlaid (paper Fig. 4), parallel coordinates of the trials, and phi_sim against phi_hw (the mismatch).

import * as echarts from "echarts/core";
import { LineChart, ParallelChart, ScatterChart } from "echarts/charts";
import { GridComponent, LegendComponent, ParallelComponent, TooltipComponent, VisualMapComponent } from "echarts/components";
import { CanvasRenderer, SVGRenderer } from "echarts/renderers";
import type { GridPoints, Study, Trial } from "../api";
import { h } from "../ui";
import { DiagnosticsPanel } from "./diagnostics";
import { downloadButtons } from "./download";

echarts.use([LineChart, ScatterChart, ParallelChart, GridComponent, LegendComponent, TooltipComponent, ParallelComponent,
  VisualMapComponent, CanvasRenderer, SVGRenderer]);

/** The trials that walked and those that fell, for a series each (a fall is drawn as a red triangle). */
function outcomes(trials: Trial[]): [string, Trial[], boolean][] {
  return [["walked", trials.filter((t) => !t.fell), false], ["fell", trials.filter((t) => t.fell), true]];
}

/** The chart drawn again by ECharts' SVG renderer (server-side mode, off the page), for a download. */
function chartSvg(chart: echarts.ECharts): SVGSVGElement {
  const off = echarts.init(null, undefined, { renderer: "svg", ssr: true, width: chart.getWidth(), height: chart.getHeight() });
  off.setOption({ ...(chart.getOption() as object), animation: false, backgroundColor: "#fff" });
  const text = off.renderToSVGString();
  off.dispose();
  return new DOMParser().parseFromString(text, "image/svg+xml").documentElement as unknown as SVGSVGElement;
}

export class Plots {
  readonly element: HTMLElement;
  private charts: Record<string, echarts.ECharts> = {};
  private resize = () => Object.values(this.charts).forEach((c) => c.resize());
  // The model's plots (importance, slices, the 2-D map, leave-one-out, the comparison) below these.
  private readonly diagnostics = new DiagnosticsPanel();

  constructor() {
    const box = (id: string, title: string) => h("figure", { class: "plot" },
      h("figcaption", { class: "row spread" }, title, downloadButtons(() => (this.charts[id] ? chartSvg(this.charts[id]) : null), id.replace("plot-", ""))),
      h("div", { class: "chart", id }));
    this.element = h("section", { class: "card plots", id: "plots" },
      box("plot-history", "Best cost so far (falls marked)"), box("plot-phi-cost", "phi against cost: grid and trials"),
      box("plot-parallel", "Trials: parallel coordinates"), box("plot-mismatch", "phi simulated against phi on the robot"),
      this.diagnostics.element);
    window.addEventListener("resize", this.resize);
  }

  dispose(): void {
    window.removeEventListener("resize", this.resize);
    Object.values(this.charts).forEach((c) => c.dispose());
  }

  private chart(id: string): echarts.ECharts {
    if (!this.charts[id]) this.charts[id] = echarts.init(this.element.querySelector<HTMLElement>(`#${id}`)!);
    return this.charts[id];
  }

  update(study: Study, trials: Trial[], grid: GridPoints | null): void {
    this.diagnostics.update(study, trials);
    const done = trials.filter((t) => t.status === "completed" && t.cost !== null).sort((a, b) => a.number - b.number);
    let best = Infinity;
    const bestLine = done.map((t) => [t.number, (best = Math.min(best, t.cost!))]);
    const base = { animation: false, tooltip: { trigger: "item" }, legend: { top: 0 } };
    // What each chart shows, readable without the canvas (for tests and screen readers).
    const history = this.element.querySelector<HTMLElement>("#plot-history")!;
    history.dataset.points = String(done.length);
    history.setAttribute("aria-label", `best cost ${done.length ? Math.min(...done.map((t) => t.cost!)).toFixed(2) : "none"} after ${done.length} trials`);
    this.chart("plot-history").setOption({
      ...base, grid: { left: 48, right: 12, top: 28, bottom: 36 },
      xAxis: { type: "value", name: "trial", minInterval: 1 }, yAxis: { type: "log", name: "cost" },
      series: [
        { name: "best so far", type: "line", step: "end", data: bestLine, showSymbol: false },
        { name: "walked", type: "scatter", data: done.filter((t) => !t.fell).map((t) => [t.number, t.cost]) },
        { name: "fell", type: "scatter", symbol: "triangle", itemStyle: { color: "#c0392b" }, data: done.filter((t) => t.fell).map((t) => [t.number, t.cost]) },
      ],
    }, true);
    const gridSeries = grid ? [
      { name: "grid: fell", type: "scatter", symbolSize: 3, itemStyle: { color: "rgba(192,57,43,0.35)" },
        data: grid.phi.map((p, i) => (grid.fell[i] ? [p, grid.cost[i]] : null)).filter(Boolean) },
      { name: "grid: walked", type: "scatter", symbolSize: 3, itemStyle: { color: "rgba(41,128,185,0.35)" },
        data: grid.phi.map((p, i) => (!grid.fell[i] ? [p, grid.cost[i]] : null)).filter(Boolean) },
    ] : [];
    this.chart("plot-phi-cost").setOption({
      ...base, grid: { left: 48, right: 12, top: 28, bottom: 36 },
      xAxis: { type: "value", name: "phi (sim)" }, yAxis: { type: "log", name: "cost" },
      series: [...gridSeries, ...outcomes(done).map(([name, some, fell]) => ({ name: `trials: ${name}`, type: "scatter", symbolSize: 10,
        ...(fell ? { symbol: "triangle", itemStyle: { color: "#c0392b" } } : { itemStyle: { color: "#27ae60" } }),
        data: some.map((t) => [t.proposal.phi_sim ?? null, t.cost, t.number]).filter((d) => d[0] !== null) }))],
    }, true);
    const dims = [...study.parameter_names, "cost"];
    this.chart("plot-parallel").setOption({
      animation: false,
      parallelAxis: dims.map((name, dim) => ({ dim, name, ...(dim < study.parameter_names.length
        ? { min: study.safe_lower[dim], max: study.safe_upper[dim] } : { type: "log" }) })),
      parallel: { left: 40, right: 50, top: 30, bottom: 20 },
      visualMap: { show: false, dimension: dims.length - 1, min: 0, max: 100, inRange: { color: ["#27ae60", "#f1c40f", "#c0392b"] } },
      // A fall is a dashed line.
      series: [{ type: "parallel", lineStyle: { width: 1.5, opacity: 0.7 }, data: done.map((t) => ({ value: [...t.params, Math.max(t.cost!, 1e-3)],
        ...(t.fell ? { lineStyle: { type: "dashed" } } : {}) })) }],
    }, true);
    const scored = done.filter((t) => t.phi_hw_comparable !== null && t.proposal.phi_sim !== undefined);
    const all = scored.flatMap((t) => [t.proposal.phi_sim as number, t.phi_hw_comparable!]);
    const lo = Math.floor(Math.min(...all, 0)), hi = Math.ceil(Math.max(...all, 1));
    this.chart("plot-mismatch").setOption({
      ...base, grid: { left: 48, right: 12, top: 28, bottom: 36 },
      xAxis: { type: "value", name: "phi sim", min: lo, max: hi }, yAxis: { type: "value", name: "phi robot", min: lo, max: hi },
      series: [
        ...outcomes(scored).map(([name, some, fell]) => ({ name, type: "scatter", symbolSize: 9, ...(fell ? { symbol: "triangle", itemStyle: { color: "#c0392b" } } : {}),
          data: some.map((t) => [t.proposal.phi_sim, t.phi_hw_comparable, t.number]) })),
        { name: "no mismatch", type: "line", showSymbol: false, lineStyle: { type: "dashed" }, data: [[lo, lo], [hi, hi]] },
      ],
    }, true);
  }
}
