// The model's panel on the study page: parameter importance, predicted against observed (leave-one-out), the
// 2-D map over two parameters the user picks, a slice per parameter, and the history compared with another
// study. The model is fetched again only when the scored trials (or the map's parameters) change; while there
// is none (fewer than 2 scored trials, a grid still building) one line says why instead of a broken plot.

import { ApiError, type Study, type Trial, api } from "../api";
import { errorText, h } from "../ui";
import { COMPARE_COLOURS, MAX_COMPARED, historyComparison } from "./compare";
import { isScored } from "./plotData";
import { type Source, downloadButtons } from "./download";
import { type StudyModel, fetchModel } from "./modelApi";
import { contourPlot, importancePlot, looPlot, slicePlot } from "./modelPlots";
import "./diagnostics.css";

const MAX_SLICES = 6;

interface Figure { element: HTMLElement; body: HTMLElement; note: HTMLElement; svg: SVGSVGElement | null }

function figure(id: string, title: string, filename: string, source: () => Source | null, ...controls: HTMLElement[]): Figure {
  const body = h("div", { class: "svg-slot" });
  const note = h("p", { class: "muted note" });
  const f: Figure = { element: h("figure", { class: "plot model-plot", id }), body, note, svg: null };
  f.element.append(h("figcaption", { class: "row spread" }, h("span", {}, title), downloadButtons(() => f.svg, filename, title, source)),
    ...(controls.length ? [h("div", { class: "row controls" }, ...controls)] : []), body, note);
  return f;
}

function show(f: Figure, svg: SVGSVGElement, note = ""): void {
  f.svg = svg;
  f.body.replaceChildren(svg);
  f.note.textContent = note;
}

function select(id: string, label: string, options: [string, string][], value: string): HTMLSelectElement {
  return h("select", { id, "aria-label": label }, ...options.map(([v, text]) => h("option", { value: v, selected: v === value }, text)));
}

export class DiagnosticsPanel {
  readonly element: HTMLElement;
  private readonly status = h("p", { id: "model-status", class: "muted" }, "Loading the model…");
  private readonly modelFigures = h("div", { class: "model-grid", id: "model-figures", hidden: true });
  private readonly importance: Figure;
  private readonly loo: Figure;
  private readonly contour: Figure;
  private readonly compare: Figure;
  private readonly slices = h("div", { class: "model-grid", id: "model-slices" });
  private readonly xSelect = h("select", { id: "contour-x", "aria-label": "map: first parameter" });
  private readonly ySelect = h("select", { id: "contour-y", "aria-label": "map: second parameter" });
  private readonly showSelect = select("contour-show", "map: what each cell shows", [["best", "best per cell"], ["mean", "mean per cell"]], "best");
  // The other studies on the comparison, picked by a checkbox each (up to MAX_COMPARED - 1).
  private readonly otherList = h("div", { class: "picker-list" }, h("span", { class: "muted" }, "Loading the studies…"));
  private readonly otherPicker = h("details", { id: "compare-with", class: "picker" }, h("summary", {}, "compare with…"), this.otherList);
  private study: Study | null = null;
  private trials: Trial[] = [];
  private model: StudyModel | null = null;
  private key = "";
  private asked = 0; // the latest request: older answers are dropped
  private studiesListed = false;
  private others: { study: Study; trials: Trial[] }[] = [];

  constructor() {
    const source = () => this.study;
    this.importance = figure("plot-importance", "Parameter importance", "importance", source);
    this.loo = figure("plot-loo", "Predicted vs observed (LOO)", "predicted_vs_observed", source);
    this.contour = figure("plot-contour", "Over two parameters", "map", source, this.xSelect, this.ySelect, this.showSelect);
    this.compare = figure("plot-compare", "Best cost so far: compare", "history_compared", source, this.otherPicker);
    for (const sel of [this.xSelect, this.ySelect]) sel.addEventListener("change", () => void this.load(true));
    this.showSelect.addEventListener("change", () => this.drawContour());
    this.otherPicker.addEventListener("toggle", () => { if ((this.otherPicker as HTMLDetailsElement).open) void this.listStudies(); });
    this.modelFigures.append(this.importance.element, this.loo.element, this.contour.element);
    this.element = h("div", { class: "diagnostics", id: "diagnostics" },
      h("h2", {}, "The model"), this.status, this.modelFigures, this.slices, h("div", { class: "model-grid tracks" }, this.compare.element));
  }

  update(study: Study, trials: Trial[]): void {
    this.study = study;
    this.trials = trials;
    if (!this.studiesListed) { this.studiesListed = true; void this.listStudies(); }
    this.drawCompare();
    void this.load(false);
  }

  private async load(force: boolean): Promise<void> {
    const study = this.study;
    if (!study) return;
    const scored = this.trials.filter(isScored);
    const x = this.xSelect.value || null, y = this.ySelect.value || null;
    const key = `${study.id}|${study.kernel}|${study.grid_id}|${scored.map((t) => `${t.id}.${t.version}`).join(",")}|${x}|${y}`;
    if (!force && key === this.key) return;
    this.key = key;
    const asked = ++this.asked;
    try {
      const model = await fetchModel(study.id, x, y);
      if (asked !== this.asked) return;
      this.model = model;
      this.draw();
    } catch (err) {
      if (asked !== this.asked) return;
      this.model = null;
      this.modelFigures.hidden = true;
      this.slices.replaceChildren();
      const why = errorText(err).replace(/^Not done: /, "");
      this.status.textContent = err instanceof ApiError && (err.status === 409 || err.status === 422) ? `No model to show yet: ${why}` : `The model could not be loaded: ${why}`;
      if (err instanceof ApiError && err.status === 422) this.key = ""; // a bad choice: let the next update retry
    }
  }

  private draw(): void {
    const m = this.model!;
    const pts = m.points;
    this.status.textContent = `Kernel ${m.kernel} on ${m.scale}, ${m.observations} scored trials, hyperparameters ${m.fitted ? "fitted" : "at their defaults"}` +
      `${m.fit_error ? ` (fit failed: ${m.fit_error})` : ""}; predictions at ${pts.used.toLocaleString()} grid points` +
      `${pts.subsampled ? ` (a seeded random subset of the ${pts.candidates.toLocaleString()} candidates)` : " (every candidate left in the safe box)"}. ` +
      `Predicted costs are clamped to what a cost can be, ${m.cost_bounds[0]} to ${m.cost_bounds[1]} (a fall costs 100 minus the distance walked)` +
      `${m.clamped ? `: ${m.clamped.toLocaleString()} of the grid points' predictions were outside it (extrapolations far from the trials)` : ""}.`;
    this.modelFigures.hidden = false;
    const ls = m.importance.some((p) => p.lengthscale !== null)
      ? ` Length scales (hover a bar) are the kernel's over the normalized parameters${m.kernel === "dog_cost" ? "; this kernel also sees phi and the grid's cost terms" : ""}.`
      : " This kernel compares simulated phi, not parameters: it has no length scales over them, so the share is the only measure.";
    show(this.importance, importancePlot(m), "Share of the variance of the predicted cost over the grid's candidates explained by each parameter alone (first-order, binned)." + ls);
    show(this.loo, looPlot(m), `The model is ${m.loo.verdict}. Each scored trial's cost against the model's prediction without it (bars: ± one predictive std). RMSE ${m.loo.rmse.toFixed(2)}` +
      `${m.loo.spearman === null ? "" : `, rank correlation ${m.loo.spearman.toFixed(2)}`}.`);
    const options = m.parameters.map((p): [string, string] => [p, p]);
    this.xSelect.replaceChildren(...options.map(([v]) => h("option", { value: v, selected: v === m.contour.x }, `x: ${v}`)));
    this.ySelect.replaceChildren(...options.map(([v]) => h("option", { value: v, selected: v === m.contour.y }, `y: ${v}`)));
    this.drawContour();
    const order = m.importance.slice(0, MAX_SLICES).map((p) => p.index);
    this.slices.replaceChildren(...order.map((k) => {
      const cut = m.slices[k];
      const f = figure(`plot-slice-${k}`, `Slice: ${cut.parameter}`, `slice_${cut.parameter}`, () => this.study);
      f.element.classList.add("plot-slice");
      show(f, slicePlot(m, cut), "Grid candidates binned by this parameter: average predicted cost ± the bins' average std; dashed: the best in each bin.");
      return f.element;
    }));
    if (m.parameters.length > MAX_SLICES) this.slices.append(h("p", { class: "muted" }, `Slices of the ${MAX_SLICES} most important of ${m.parameters.length} parameters.`));
  }

  private drawContour(): void {
    const m = this.model;
    if (!m) return;
    const what = this.showSelect.value === "mean" ? "mean" : "best";
    show(this.contour, contourPlot(m, what), `The grid's candidates binned over ${m.contour.x} and ${m.contour.y}: each cell's ${what === "best" ? "lowest" : "average"} predicted cost. ` +
      "The model predicts only where the simulation is known (grid points), so empty cells stay empty.");
  }

  /** The studies that can be compared with this one (those made since show too, the list is made on opening). */
  private async listStudies(): Promise<void> {
    const studies = await api.studies().catch(() => null);
    if (!studies) return;
    const mine = this.study?.id;
    const picked = new Set(this.others.map((o) => o.study.id));
    const full = picked.size >= MAX_COMPARED - 1;
    const boxes = studies.filter((st) => st.id !== mine).map((st) => {
      const box = h("input", { type: "checkbox", value: String(st.id), checked: picked.has(st.id), disabled: full && !picked.has(st.id) }) as HTMLInputElement;
      box.addEventListener("change", () => void this.pick(st.id, box.checked));
      return h("label", { title: full && !picked.has(st.id) ? `at most ${MAX_COMPARED} studies on one chart` : "" }, box, ` ${st.id}: ${st.name}`);
    });
    this.otherList.replaceChildren(...(boxes.length ? boxes : [h("span", { class: "muted" }, "no other study yet")]));
  }

  private async pick(id: number, on: boolean): Promise<void> {
    if (!on) this.others = this.others.filter((o) => o.study.id !== id);
    else if (this.others.length < MAX_COMPARED - 1 && !this.others.some((o) => o.study.id === id)) {
      try {
        const [study, trials] = await Promise.all([api.study(id), api.allTrials(id)]);
        this.others = [...this.others, { study, trials }].slice(0, MAX_COMPARED - 1);
      } catch (err) {
        this.compare.note.textContent = errorText(err);
        return;
      }
    }
    void this.listStudies();
    this.drawCompare();
  }

  private drawCompare(): void {
    if (!this.study) return;
    const series = [this.study, ...this.others.map((o) => o.study)].map((st, i) => ({ studyId: st.id, name: st.name,
      colour: COMPARE_COLOURS[i], trials: i === 0 ? this.trials : this.others[i - 1].trials }));
    show(this.compare, historyComparison(series), this.others.length
      ? `Up to ${MAX_COMPARED} studies, by trial number; a triangle is a fall.` : "Pick other studies to compare with (up to 4).");
  }
}
