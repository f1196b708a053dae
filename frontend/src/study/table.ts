// The trials table: server-side paging, sorting by any column (the parameters too) and filters (status, origin,
// outcome, words in the notes), so thousands of trials stay fast.

import { type Trial, api } from "../api";
import { TrialOrigin, TrialStatus } from "../api-types";
import { PHI_HELP } from "../numbers";
import { percent, statusLabel, walkPrediction } from "./risk";
import { fmt, h } from "../ui";

const PAGE = 50;
const OUTCOMES = ["walked", "fell", "unscored"];

export interface TableState {
  status: string;
  origin: string;
  outcome: string;
  notes: string;
  order: string;
  offset: number;
  params: number[]; // the parameters shown as columns, by index in the space's order
  pickerOpen?: boolean; // the parameter picker stays open across the table's redraws
}

export function newTableState(): TableState {
  return { status: "", origin: "", outcome: "", notes: "", order: "-number", offset: 0, params: [] };
}

/** The next order when a column's header is clicked: ascending first, then descending, by the same key. */
export function nextOrder(order: string, key: string): string {
  return order === key ? `-${key}` : key;
}

interface Column {
  label: string;
  sort: string; // the endpoint's `order` key
  title?: string;
  num?: boolean;
  cell: (t: Trial) => Node | string | number;
}

function outcome(t: Trial): string {
  return t.fell === null ? "–" : t.fell ? `fell at ${fmt(t.x_fall)} m` : "walked";
}

function costCell(t: Trial): Node {
  const note = t.excluded ? " excluded" : t.flags?.length ? " flagged" : "";
  return h("span", { title: t.excluded ? "excluded from the model and the best cost" : t.flags?.length ? "flagged, included by an operator" : "" },
    fmt(t.cost), note ? h("span", { class: "muted" }, note) : "");
}

/** The table's columns: the trial's facts, then one per parameter picked (`params`, in the space's order). */
export function columns(paramNames: string[], params: number[]): Column[] {
  const base: Column[] = [
    { label: "#", sort: "number", num: true, cell: (t) => t.number },
    { label: "status", sort: "status", cell: (t) => h("span", { class: `badge ${t.status}`, title: t.withdrawn ? t.reason ?? "" : "" }, statusLabel(t)) },
    { label: "origin", sort: "origin", cell: (t) => t.origin },
    { label: "cost", sort: "cost", num: true, cell: costCell },
    { label: "outcome", sort: "outcome", cell: outcome },
    { label: "P(walk)", sort: "p_walk", num: true, title: "the walk model's predicted probability of walking, as proposed",
      cell: (t) => { const w = walkPrediction(t.proposal); return w ? percent(w.probability) : "–"; } },
    { label: "phi sim", sort: "phi_sim", num: true, title: `phi_sim: ${PHI_HELP} Over the grid window.`,
      cell: (t) => fmt(t.proposal.phi_sim as number | undefined) },
    { label: "phi robot", sort: "phi_robot", num: true,
      title: `phi_hw_comparable: the robot's phi over the grid window (comparable with phi sim). ${PHI_HELP}`,
      cell: (t) => fmt(t.phi_hw_comparable) },
  ];
  const picked: Column[] = [...params].sort((a, b) => a - b).filter((i) => i < paramNames.length).map((i) => (
    { label: paramNames[i], sort: `param:${i}`, num: true, cell: (t: Trial) => fmt(t.params[i]) }));
  return [...base, ...picked, { label: "notes", sort: "notes", cell: (t) => h("span", { class: "notes-cell" }, t.notes.slice(0, 60)) }];
}

function choice(id: string, label: string, values: string[], value: string, all: string, onChange: (v: string) => void): HTMLSelectElement {
  const select = h("select", { id, "aria-label": label },
    h("option", { value: "", selected: value === "" }, all),
    ...values.map((v) => h("option", { value: v, selected: v === value }, v))) as HTMLSelectElement;
  select.addEventListener("change", () => onChange(select.value));
  return select;
}

/** Which parameters are columns: a checkbox each, in a fold that stays open while the operator picks. */
function parameterPicker(paramNames: string[], state: TableState, onState: () => void): HTMLElement {
  const boxes = paramNames.map((name, i) => {
    const box = h("input", { type: "checkbox", value: String(i), checked: state.params.includes(i), "data-param": name }) as HTMLInputElement;
    box.addEventListener("change", () => {
      state.params = box.checked ? [...state.params, i] : state.params.filter((j) => j !== i);
      state.pickerOpen = true;
      onState();
    });
    return h("label", {}, box, ` ${name}`);
  });
  const picker = h("details", { id: "param-columns", class: "picker", open: state.pickerOpen ?? false },
    h("summary", {}, `parameters${state.params.length ? ` (${state.params.length})` : ""}`), h("div", { class: "picker-list" }, ...boxes));
  picker.addEventListener("toggle", () => { state.pickerOpen = (picker as HTMLDetailsElement).open; });
  return picker;
}

export async function trialsTable(studyId: number, state: TableState, selected: number | null, paramNames: string[],
                                  onSelect: (t: Trial) => void, onState: () => void): Promise<HTMLElement> {
  const page = await api.trials(studyId, { status: state.status || undefined, origin: state.origin || undefined,
    outcome: state.outcome || undefined, notes: state.notes || undefined, order: state.order, limit: PAGE, offset: state.offset });
  const refilter = (key: "status" | "origin" | "outcome" | "notes") => (v: string) => {
    state[key] = v;
    state.offset = 0;
    onState();
  };
  const notes = h("input", { id: "notes-filter", type: "search", placeholder: "notes contain…", value: state.notes,
    "aria-label": "filter by words in the notes", maxlength: 200 }) as HTMLInputElement;
  notes.addEventListener("change", () => refilter("notes")(notes.value.trim()));
  const paramPicker = parameterPicker(paramNames, state, onState);
  const filters = h("div", { class: "row", id: "trial-filters" },
    choice("status-filter", "filter by status", [...TrialStatus], state.status, "all statuses", refilter("status")),
    choice("origin-filter", "filter by origin", [...TrialOrigin], state.origin, "all origins", refilter("origin")),
    choice("outcome-filter", "filter by outcome", OUTCOMES, state.outcome, "all outcomes", refilter("outcome")),
    notes, paramPicker);
  const cols = columns(paramNames, state.params);
  const header = cols.map((c) => {
    const active = state.order.replace(/^-/, "") === c.sort;
    const arrow = active ? (state.order.startsWith("-") ? " ▼" : " ▲") : "";
    const b = h("button", { type: "button", class: "link", "aria-label": `sort by ${c.label}`, "data-sort": c.sort }, c.label + arrow);
    b.addEventListener("click", () => {
      state.order = nextOrder(state.order, c.sort);
      state.offset = 0;
      onState();
    });
    return h("th", { title: c.title ?? "", "aria-sort": active ? (state.order.startsWith("-") ? "descending" : "ascending") : "none" }, b);
  });
  const rows = page.items.map((t) => {
    const tr = h("tr", { tabindex: 0, class: t.id === selected ? "selected" : "", "data-trial": t.id, "data-status": t.status },
      ...cols.map((c) => h("td", { class: c.num ? "num" : "" }, c.cell(t))));
    const pick = () => onSelect(t);
    tr.addEventListener("click", pick);
    tr.addEventListener("keydown", (e) => { if (e.key === "Enter") pick(); });
    return tr;
  });
  const prev = h("button", { type: "button", class: "secondary", disabled: state.offset === 0 }, "‹ previous");
  const next = h("button", { type: "button", class: "secondary", disabled: state.offset + PAGE >= page.total }, "next ›");
  prev.addEventListener("click", () => { state.offset = Math.max(0, state.offset - PAGE); onState(); });
  next.addEventListener("click", () => { state.offset += PAGE; onState(); });
  const first = page.total ? state.offset + 1 : 0;
  return h("section", { class: "card", id: "trials" },
    h("div", { class: "row spread" }, h("h2", {}, "Trials"), filters),
    h("div", { class: "table-scroll" }, h("table", { class: "table" }, h("thead", {}, h("tr", {}, ...header)), h("tbody", {}, ...rows))),
    h("div", { class: "row spread" }, h("span", { class: "muted", id: "trials-count" }, `${first}–${state.offset + page.items.length} of ${page.total}`),
      h("div", { class: "row" }, prev, next)));
}
