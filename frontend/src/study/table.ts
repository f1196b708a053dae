// The trials table: server-side paging, sorting and status filter, so thousands of trials stay fast.

import { type Trial, api } from "../api";
import { TrialStatus } from "../api-types";
import { PHI_HELP } from "../numbers";
import { statusLabel } from "./risk";
import { fmt, h } from "../ui";

const STATUSES = ["", ...TrialStatus]; // "": all
const PAGE = 50;

export interface TableState {
  status: string;
  order: string;
  offset: number;
}

export function newTableState(): TableState {
  return { status: "", order: "-number", offset: 0 };
}

export async function trialsTable(studyId: number, state: TableState, selected: number | null,
                                  onSelect: (t: Trial) => void, onState: () => void): Promise<HTMLElement> {
  const page = await api.trials(studyId, { status: state.status || undefined, order: state.order, limit: PAGE, offset: state.offset });
  const filter = h("select", { id: "status-filter", "aria-label": "filter by status" },
    ...STATUSES.map((s) => h("option", { value: s, selected: s === state.status }, s || "all statuses")));
  filter.addEventListener("change", () => {
    state.status = filter.value;
    state.offset = 0;
    onState();
  });
  const sortable = (label: string, key: string) => {
    const active = state.order.replace("-", "") === key;
    const arrow = active ? (state.order.startsWith("-") ? " ▼" : " ▲") : "";
    const b = h("button", { type: "button", class: "link", "aria-label": `sort by ${label}` }, label + arrow);
    b.addEventListener("click", () => {
      state.order = active && !state.order.startsWith("-") ? `-${key}` : key;
      onState();
    });
    return h("th", {}, b);
  };
  const rows = page.items.map((t) => {
    const tr = h("tr", { tabindex: 0, class: t.id === selected ? "selected" : "", "data-trial": t.id, "data-status": t.status },
      h("td", { class: "num" }, t.number),
      h("td", {}, h("span", { class: `badge ${t.status}`, title: t.withdrawn ? t.reason ?? "" : "" }, statusLabel(t))),
      h("td", {}, t.origin),
      h("td", { class: "num", title: t.excluded ? "excluded from the model and the best cost" : t.flags?.length ? "flagged, included by an operator" : "" },
        fmt(t.cost), t.excluded ? h("span", { class: "muted" }, " excluded") : t.flags?.length ? h("span", { class: "muted" }, " flagged") : ""),
      h("td", {}, t.fell === null ? "–" : t.fell ? `fell at ${fmt(t.x_fall)} m` : "walked"),
      h("td", { class: "num" }, fmt(t.proposal.phi_sim as number | undefined)),
      h("td", { class: "num" }, fmt(t.phi_hw_comparable)),
      h("td", { class: "notes-cell" }, t.notes.slice(0, 60)));
    const pick = () => onSelect(t);
    tr.addEventListener("click", pick);
    tr.addEventListener("keydown", (e) => { if (e.key === "Enter") pick(); });
    return tr;
  });
  const prev = h("button", { type: "button", class: "secondary", disabled: state.offset === 0 }, "‹ newer");
  const next = h("button", { type: "button", class: "secondary", disabled: state.offset + PAGE >= page.total }, "older ›");
  prev.addEventListener("click", () => { state.offset = Math.max(0, state.offset - PAGE); onState(); });
  next.addEventListener("click", () => { state.offset += PAGE; onState(); });
  const first = page.total ? state.offset + 1 : 0;
  return h("section", { class: "card", id: "trials" },
    h("div", { class: "row spread" }, h("h2", {}, "Trials"), filter),
    h("div", { class: "table-scroll" }, h("table", { class: "table" },
      h("thead", {}, h("tr", {}, sortable("#", "number"), h("th", {}, "status"), h("th", {}, "origin"), sortable("cost", "cost"),
        h("th", {}, "outcome"), h("th", { title: `phi_sim: ${PHI_HELP} Over the grid window.` }, "phi sim"),
        h("th", { title: `phi_hw_comparable: the robot's phi over the grid window (comparable with phi sim). ${PHI_HELP}` }, "phi robot"), h("th", {}, "notes"))),
      h("tbody", {}, ...rows))),
    h("div", { class: "row spread" }, h("span", { class: "muted", id: "trials-count" }, `${first}–${state.offset + page.items.length} of ${page.total}`),
      h("div", { class: "row" }, prev, next)));
}
