// The study page: header and controls, grid build progress, the trial card, the trials table, the plots,
// workers and jobs; kept live by polling the study's revision (a change shows within about a second).

import { type Grid, type GridPoints, type Study, type Trial, api } from "../api";
import { act, fmt, h, toast } from "../ui";
import { trialCard } from "./card";
import { Plots } from "./plots";
import { newTableState, trialsTable } from "./table";
import { openViewer } from "./viewer";

const POLL_MS = 1000;
const ACTIVE = ["running", "approved", "proposed"];

export async function renderStudy(root: HTMLElement, id: number): Promise<() => void> {
  const meta = await api.meta();
  const header = h("section", { id: "study-header" });
  const progress = h("section", { id: "grid-progress" });
  const cardSlot = h("div", { id: "card-slot" });
  const tableSlot = h("div", { id: "table-slot" });
  const jobsSlot = h("section", { class: "card", id: "jobs" });
  const stale = h("div", { id: "stale", class: "banner", hidden: true });
  const plots = new Plots();
  root.append(header, progress, stale, h("div", { class: "columns" }, h("div", {}, cardSlot, jobsSlot), h("div", {}, tableSlot)), plots.element);

  const tableState = newTableState();
  let selected: number | null = null;
  let revision = "";
  let gridPoints: GridPoints | null = null;
  let cardKey = "";
  let stopped = false;
  let forceCard = false; // after this browser's own action the card re-renders even if it has edits

  async function refresh(): Promise<void> {
    const study = await api.study(id);
    const grid = study.grid_id !== null ? await api.grid(study.grid_id) : null;
    const trials = await api.allTrials(id);
    if (grid?.status === "complete" && !gridPoints) gridPoints = await api.gridPoints(grid.id, 3000);
    renderHeader(study, grid);
    renderProgress(grid);
    const space = meta.spaces[study.space];
    const current = (selected !== null ? trials.find((t) => t.id === selected) : undefined)
      ?? ACTIVE.map((s) => trials.filter((t) => t.status === s).sort((a, b) => a.number - b.number)[0]).find(Boolean) ?? null;
    const key = current ? `${current.id}.${current.version}.${current.notes_version}.${current.preview_status}` : "none";
    const oldCard = cardSlot.firstElementChild as HTMLElement | null;
    if (key !== cardKey) {
      if (!forceCard && oldCard?.dataset.dirty && oldCard.dataset.trial === String(current?.id)) {
        stale.hidden = false;
        stale.replaceChildren("This trial changed in another browser. ",
          h("button", { type: "button", class: "link", onclick: () => { cardKey = ""; stale.hidden = true; void refresh(); } }, "Show the new state"),
          " (your unsaved text will be lost).");
      } else {
        cardKey = key;
        stale.hidden = true;
        const done = trials.filter((t) => t.status === "completed");
        const card = trialCard(current, {
          study, spaceLower: space.lower, spaceUpper: space.upper, allFell: done.length && done.every((t) => t.fell) ? done.length : 0,
          onChanged: () => { forceCard = true; void tick(true); }, openViewer: (t: Trial, source) => openViewer(t, source),
        });
        card.addEventListener("input", () => (card.dataset.dirty = "1"));
        cardSlot.replaceChildren(card);
      }
    }
    forceCard = false;
    tableSlot.replaceChildren(await trialsTable(id, tableState, current?.id ?? null, (t) => { selected = t.id; cardKey = ""; void refresh(); },
      () => void refresh()));
    plots.update(study, trials, gridPoints);
    void renderJobs();
  }

  function renderHeader(study: Study, grid: Grid | null): void {
    const propose = h("button", { type: "button", id: "propose" }, "Propose");
    const count = h("select", { id: "propose-count", "aria-label": "how many to propose together" },
      ...[1, 2, 3, 4, 5].map((n) => h("option", { value: String(n) }, n === 1 ? "1 trial" : `batch of ${n}`)));
    propose.addEventListener("click", async () => {
      if (await act(propose, () => api.propose(id, Number(count.value)), "Proposed")) void tick(true);
    });
    const statusButtons = ["active", "paused", "done"].filter((s) => s !== study.status).map((s) => {
      const b = h("button", { type: "button", class: "secondary", id: `status-${s}` }, { active: "Resume", paused: "Pause", done: "Mark done" }[s]!);
      b.addEventListener("click", async () => { if (await act(b, () => api.setStudyStatus(id, s, study.version))) void tick(true); });
      return b;
    });
    const invite = h("button", { type: "button", class: "secondary", id: "invite" }, "Sign in another browser…");
    invite.addEventListener("click", () => act(invite, async () => {
      const link = await api.loginLink("browser at the robot");
      const url = `${location.origin}${link.path}`;
      await navigator.clipboard?.writeText(url).catch(() => undefined);
      toast(`One-time sign-in link (copied): ${url}`);
    }));
    const counts = Object.entries(study.trial_counts).map(([k, v]) => `${v} ${k}`).join(" · ") || "no trials yet";
    header.replaceChildren(
      h("div", { class: "row spread" },
        h("h1", {}, study.name, " ", h("span", { class: `badge ${study.status}`, id: "study-status" }, study.status)),
        h("div", { class: "row" }, count, propose, ...statusButtons, invite)),
      h("p", { class: "muted" }, `${study.space} · kernel ${study.kernel} (${study.acquisition}, hyperparameters ${study.hyper_policy}) · profile ${study.profile}, ${study.seconds} s · ${study.cost_kind} cost · robot ${study.robot.kind}`),
      h("p", {}, h("strong", { id: "best-cost" }, `best cost ${fmt(study.best_cost)}`), ` · ${counts} · budget ${study.trial_budget} · `,
        h("a", { href: `/api/v1/studies/${id}/export?format=csv`, download: "" }, "CSV"), " · ",
        h("a", { href: `/api/v1/studies/${id}/export?format=json`, download: "" }, "JSON"), grid ? ` · grid ${grid.id}: ${grid.size} points, ${grid.seconds} s each` : ""),
    );
  }

  function renderProgress(grid: Grid | null): void {
    if (!grid || grid.status === "complete") { progress.replaceChildren(); return; }
    const pct = Math.round(100 * grid.progress.fraction);
    progress.replaceChildren(h("div", { class: "card" },
      h("label", { for: "grid-bar" }, `Grid ${grid.id} ${grid.status}: ${grid.progress.points_done} of ${grid.size} points simulated (${pct}%)`),
      h("progress", { id: "grid-bar", max: 100, value: pct }),
      ...grid.failures.map((f) => h("p", { class: "error" }, f))));
  }

  async function renderJobs(): Promise<void> {
    const jobs = await api.jobs().catch(() => null);
    if (!jobs) return;
    const workers = (jobs.workers as { name?: string; address?: string; nthreads?: number }[] | undefined) ?? [];
    const line = (label: string, v: unknown) => h("li", {}, `${label}: ${Object.entries((v ?? {}) as Record<string, number>).map(([k, n]) => `${n} ${k}`).join(", ") || "none"}`);
    jobsSlot.replaceChildren(h("h2", {}, "Workers and jobs"),
      h("ul", {}, h("li", {}, `${workers.length} worker${workers.length === 1 ? "" : "s"}`), h("li", {}, `in flight: ${jobs.in_flight}`),
        line("grid chunks", jobs.grid_chunks), line("previews", jobs.previews)));
  }

  async function tick(force = false): Promise<void> {
    if (stopped) return;
    try {
      const r = await api.revision(id);
      if (force || r.revision !== revision) {
        revision = r.revision;
        await refresh();
      }
    } catch (err) {
      if (force) toast(String(err instanceof Error ? err.message : err), "error");
    }
  }

  await tick(true);
  const timer = window.setInterval(() => void tick(), POLL_MS);
  return () => {
    stopped = true;
    window.clearInterval(timer);
    plots.dispose();
  };
}
