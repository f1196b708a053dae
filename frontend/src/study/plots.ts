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
import { COST_SCALE, FELL, GRID_FELL, GRID_WALKED, INK, WALKED } from "./palette";
import { bestCostLabel, bestSoFar, costPoints, defaultParallelAxes, gridPhiCost, mismatch, mismatchPoint, outcomes, parallelRows,
  scoredTrials, trialPhiCost } from "./plotData";

echarts.use([LineChart, ScatterChart, ParallelChart, GridComponent, LegendComponent, TooltipComponent, ParallelComponent,
  VisualMapComponent, CanvasRenderer, SVGRenderer]);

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
  private study: Study | null = null; // the downloads' title and file name

  // The parallel coordinates' parameter axes: the operator's pick, or null for the default (defaultParallelAxes).
  private parallelAxes: number[] | null = null;
  private readonly axesList = h("div", { class: "picker-list" });
  private readonly axesPicker = h("details", { id: "parallel-axes", class: "picker" }, h("summary", {}, "axes"), this.axesList);
  private last: { trials: Trial[]; grid: GridPoints | null } | null = null;

  constructor() {
    const box = (id: string, title: string, ...controls: HTMLElement[]) => h("figure", { class: "plot" },
      h("figcaption", { class: "row spread" }, title, h("span", { class: "row" }, ...controls,
        downloadButtons(() => (this.charts[id] ? chartSvg(this.charts[id]) : null), id.replace("plot-", ""), title, () => this.study))),
      h("div", { class: "chart", id }));
    this.element = h("section", { class: "card plots", id: "plots" },
      box("plot-history", "Best cost so far (falls marked)"), box("plot-phi-cost", "phi against cost: grid and trials"),
      box("plot-parallel", "Trials: parallel coordinates", this.axesPicker), box("plot-mismatch", "phi simulated against phi on the robot"),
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
    this.study = study;
    this.last = { trials, grid };
    this.diagnostics.update(study, trials);
    const done = scoredTrials(trials);
    const base = { animation: false, tooltip: { trigger: "item" }, legend: { top: 0 } };
    // What each chart shows, readable without the canvas (for tests and screen readers).
    const history = this.element.querySelector<HTMLElement>("#plot-history")!;
    history.dataset.points = String(done.length);
    history.setAttribute("aria-label", bestCostLabel(done));
    this.chart("plot-history").setOption({
      ...base, grid: { left: 48, right: 12, top: 28, bottom: 36 },
      xAxis: { type: "value", name: "trial", minInterval: 1 }, yAxis: { type: "log", name: "cost" },
      series: [
        { name: "best so far", type: "line", step: "end", data: bestSoFar(done), showSymbol: false, itemStyle: { color: INK }, lineStyle: { color: INK } },
        { name: "walked", type: "scatter", itemStyle: { color: WALKED }, data: costPoints(done, false) },
        { name: "fell", type: "scatter", symbol: "triangle", itemStyle: { color: FELL }, data: costPoints(done, true) },
      ],
    }, true);
    const gridPoints = grid ? gridPhiCost(grid) : null;
    const gridSeries = gridPoints ? [
      { name: "grid: fell", type: "scatter", symbolSize: 3, itemStyle: { color: GRID_FELL }, data: gridPoints.fell },
      { name: "grid: walked", type: "scatter", symbolSize: 3, itemStyle: { color: GRID_WALKED }, data: gridPoints.walked },
    ] : [];
    this.chart("plot-phi-cost").setOption({
      ...base, grid: { left: 48, right: 12, top: 28, bottom: 36 },
      xAxis: { type: "value", name: "phi (sim)" }, yAxis: { type: "log", name: "cost" },
      series: [...gridSeries, ...outcomes(done).map(([name, some, fell]) => ({ name: `trials: ${name}`, type: "scatter", symbolSize: 10,
        ...(fell ? { symbol: "triangle", itemStyle: { color: FELL } } : { itemStyle: { color: WALKED } }),
        data: trialPhiCost(some) }))],
    }, true);
    const axes = this.parallelAxes ?? defaultParallelAxes(done, study.safe_lower, study.safe_upper);
    this.renderAxesPicker(study, axes);
    const dims = [...axes.map((i) => study.parameter_names[i]), "cost"];
    const parallel = this.element.querySelector<HTMLElement>("#plot-parallel")!;
    parallel.dataset.axes = dims.join(",");
    this.chart("plot-parallel").setOption({
      animation: false,
      parallelAxis: dims.map((name, dim) => ({ dim, name, nameTextStyle: { fontSize: 10 }, ...(dim < axes.length
        ? { min: study.safe_lower[axes[dim]], max: study.safe_upper[axes[dim]] } : { type: "log" }) })),
      parallel: { left: 40, right: 50, top: 30, bottom: 20 },
      visualMap: { show: false, dimension: dims.length - 1, min: 0, max: 100, inRange: { color: COST_SCALE } },
      // A fall is a dashed line.
      series: [{ type: "parallel", lineStyle: { width: 1.5, opacity: 0.7 }, data: parallelRows(done, axes) }],
    }, true);
    const { trials: both, lo, hi } = mismatch(done);
    this.chart("plot-mismatch").setOption({
      ...base, grid: { left: 48, right: 12, top: 28, bottom: 36 },
      xAxis: { type: "value", name: "phi sim", min: lo, max: hi }, yAxis: { type: "value", name: "phi robot", min: lo, max: hi },
      series: [
        ...outcomes(both).map(([name, some, fell]) => ({ name, type: "scatter", symbolSize: 9, ...(fell ? { symbol: "triangle", itemStyle: { color: FELL } } : { itemStyle: { color: WALKED } }),
          data: some.map(mismatchPoint) })),
        { name: "no mismatch", type: "line", showSymbol: false, lineStyle: { type: "dashed" }, data: [[lo, lo], [hi, hi]] },
      ],
    }, true);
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
