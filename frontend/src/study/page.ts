// The study page: header and controls, grid build progress, the trial card, the trials table, the plots,
// workers and jobs; kept live by polling the study's revision (a change shows within about a second). The
// revision says what changed, and only that is fetched again: the study, the grid, or the trials changed
// since the last one seen (never the whole export after the first load).

import * as echarts from "echarts/core";
import { type Grid, type GridPoints, type PoolState, type Study, type Trial, type TrialPage, api, request } from "../api";
import { may } from "../access";
import { gridWindowHelp } from "../numbers";
import { act, ask, errorText, fmt, h, toast } from "../ui";
import { trialCard } from "./card";
import { etaText } from "./eta";
import { manualTrialDialog } from "./manual";
import { Plots } from "./plots";
import { newTableState, trialsTable } from "./table";
import { ViewerPanel } from "./viewer";

const POLL_MS = 1000;
const BUILD_POLL_MS = 2000;
const ACTIVE = ["running", "approved", "proposed"];

/** The parts of a study revision: `{last audit entry}.{finished previews}.{finished chunks}.{grid status}.{version}`. */
interface Parts { last: number; previews: string; chunks: string; gridStatus: string; version: string }

function parseRevision(revision: string): Parts | null {
  const [last, previews, chunks, gridStatus, version] = revision.split(".");
  return version === undefined || !/^\d+$/.test(last) ? null : { last: Number(last), previews, chunks, gridStatus, version };
}

/** Trials changed after audit entry `since`, and those named (their previews were pending). */
function changedTrials(id: number, since: number, ids: number[]): Promise<TrialPage> {
  const p = new URLSearchParams({ changed_since: String(since), limit: "10000" });
  if (ids.length) p.set("ids", ids.join(","));
  return request<TrialPage>("GET", `/studies/${id}/trials?${p}`);
}

export async function renderStudy(root: HTMLElement, id: number): Promise<() => void> {
  const meta = await api.meta();
  const header = h("section", { id: "study-header" });
  const progress = h("section", { id: "grid-progress" });
  const cardSlot = h("div", { id: "card-slot" });
  const tableSlot = h("div", { id: "table-slot" });
  const jobsSlot = h("section", { class: "card", id: "jobs" });
  const stale = h("div", { id: "stale", class: "banner", hidden: true });
  const plots = new Plots();
  const viewer = new ViewerPanel();
  root.append(header, progress, stale, h("div", { class: "columns" }, h("div", {}, cardSlot, viewer.element, jobsSlot), h("div", {}, tableSlot)), plots.element);

  const tableState = newTableState();
  let selected: number | null = null;
  let revision = "";
  let gridPoints: GridPoints | null = null;
  let cardKey = "";
  let stopped = false;
  let batch = 1; // the batch size chosen, kept across header re-renders
  let forceCard = false; // after this browser's own action the card re-renders even if it has edits
  let buildingGrid: number | null = null; // the study's grid while it builds

  let study: Study | null = null;
  let grid: Grid | null = null;
  let trials: Trial[] = [];
  let shown: Parts | null = null; // the revision the page shows

  // Fetch what changed between the revision shown and `next` (everything on the first load), then render.
  async function refresh(next: string, force: boolean): Promise<void> {
    const now = parseRevision(next);
    const was = shown;
    const all = was === null || now === null;
    const trialsChanged = all || now.last !== was.last || now.previews !== was.previews;
    if (all || now.last !== was.last || now.version !== was.version || !study) study = await api.study(id);
    if (study.grid_id === null) grid = null;
    else if (all || !grid || now.chunks !== was.chunks || now.gridStatus !== was.gridStatus) grid = await api.grid(study.grid_id);
    if (all) trials = await api.allTrials(id);
    else if (trialsChanged) {
      const pending = trials.filter((t) => t.preview_status === "pending").map((t) => t.id);
      const changed = await changedTrials(id, was.last, pending);
      const byId = new Map(trials.map((t) => [t.id, t]));
      for (const t of changed.items) byId.set(t.id, t);
      trials = [...byId.values()].sort((a, b) => a.number - b.number);
    }
    shown = now;
    if (!trialsChanged && !force && grid?.status === "building") { // only the build moved
      renderProgress(grid);
      void renderJobs();
      return;
    }
    renderHeader(study, grid);
    renderProgress(grid);
    buildingGrid = grid?.status === "building" ? grid.id : null;
    const space = meta.spaces[study.space];
    const current = (selected !== null ? trials.find((t) => t.id === selected) : undefined)
      ?? ACTIVE.map((s) => trials.filter((t) => t.status === s).sort((a, b) => a.number - b.number)[0]).find(Boolean) ?? null;
    const search = (current?.proposal.neighbourhood as { status?: string } | undefined)?.status ?? "";
    const key = current ? `${current.id}.${current.version}.${current.notes_version}.${current.preview_status}.${search}` : "none";
    const oldCard = cardSlot.firstElementChild as HTMLElement | null;
    if (key !== cardKey) {
      if (!forceCard && oldCard?.dataset.dirty) {
        // Never throw away what the operator is typing: say what changed and let them choose.
        stale.hidden = false;
        stale.replaceChildren(oldCard.dataset.trial === String(current?.id) ? "This trial changed in another browser. "
          : "Another trial is now current. ",
          h("button", { type: "button", class: "link", onclick: () => { forceCard = true; stale.hidden = true; void tick(true); } }, "Show the new state"),
          " (your unsaved text will be lost).");
      } else {
        cardKey = key;
        stale.hidden = true;
        disposeCharts(oldCard);
        const done = trials.filter((t) => t.status === "completed");
        const card = trialCard(current, {
          study, spaceLower: space.lower, spaceUpper: space.upper, units: space.units, gridSeconds: grid?.seconds ?? null, allFell: done.length && done.every((t) => t.fell) ? done.length : 0,
          onChanged: () => { forceCard = true; void tick(true); }, openViewer: (t: Trial, source) => void viewer.open(t, source),
        });
        card.addEventListener("input", () => (card.dataset.dirty = "1"));
        cardSlot.replaceChildren(card);
      }
    }
    forceCard = false;
    tableSlot.replaceChildren(await trialsTable(id, tableState, current?.id ?? null, (t) => { selected = t.id; forceCard = true; void tick(true); },
      () => void tick(true)));
    plots.update(study, trials, gridPoints);
    void renderJobs();
  }

  function renderHeader(study: Study, grid: Grid | null): void {
    const propose = h("button", { type: "button", id: "propose" }, "Propose");
    const count = h("select", { id: "propose-count", "aria-label": "how many to propose together" },
      ...[1, 2, 3, 4, 5].map((n) => h("option", { value: String(n), selected: n === batch }, n === 1 ? "1 trial" : `batch of ${n}`)));
    count.addEventListener("change", () => (batch = Number(count.value)));
    propose.addEventListener("click", async () => {
      if (await act(propose, () => api.propose(id, Number(count.value)), "Proposed")) void tick(true);
    });
    const statusButtons = ["active", "paused", "done", "archived"].filter((s) => s !== study.status).map((s) => {
      const b = h("button", { type: "button", class: "secondary", id: `status-${s}` },
        { active: study.status === "archived" ? "Restore" : "Resume", paused: "Pause", done: "Mark done", archived: "Archive…" }[s]!);
      b.addEventListener("click", async () => {
        // Archiving hides the study from the list and stops its proposals (Restore undoes it): ask first.
        if (s === "archived" && !await ask(`Archive "${study.name}"? It leaves the studies list (shown again with "show archived") and proposes nothing until restored.`, [])) return;
        if (await act(b, () => api.setStudyStatus(id, s, study.version))) void tick(true);
      });
      return b;
    });
    const copy = h("button", { type: "button", class: "secondary", id: "copy-study" }, "Copy…");
    copy.addEventListener("click", async () => {
      let name = `${study.name} (copy)`;
      for (;;) { // a refused name (taken, empty) is asked again, as typed
        const v = await ask("A new study with these settings (the same grid and known controllers; no trials)",
          [{ name: "name", label: "Name of the copy", value: name, required: true }]);
        if (!v) return;
        name = v.name;
        try {
          const made = await api.copyStudy(id, name);
          toast(`Copied to study ${made.id}`);
          location.hash = `#/studies/${made.id}`;
          return;
        } catch (err) {
          toast(errorText(err), "error");
        }
      }
    });
    const manual = h("button", { type: "button", class: "secondary", id: "manual-trial" }, "Manual trial…");
    manual.addEventListener("click", async () => {
      const space = meta.spaces[study.space];
      const start = space.defaults.map((v, i) => Math.min(study.safe_upper[i], Math.max(study.safe_lower[i], v)));
      const made = await manualTrialDialog(study, space, start);
      if (made) { toast(`Trial ${made.number} added`); selected = made.id; forceCard = true; void tick(true); }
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
        // Only what this caller may do (GET /me): a viewer sees the study, not the operator's controls.
        may("operate") ? h("div", { class: "row" }, count, propose, manual, ...statusButtons, copy, invite) : h("span", { class: "muted", id: "read-only" },
          may("run") ? "robot side: start, abort and score trials" : "read only")),
      h("p", { class: "muted" }, `${study.space} · kernel ${study.kernel} (${study.acquisition}, hyperparameters ${study.hyper_policy}) · profile ${study.profile}, ${study.seconds} s · ${study.cost_kind} cost · robot ${study.robot.kind}`),
      h("p", {}, h("strong", { id: "best-cost" }, `best cost ${fmt(study.best_cost)}`), ` · ${counts} · budget ${study.trial_budget} · `,
        exportLink(id, "csv"), " · ", exportLink(id, "json"),
        grid ? h("span", { id: "grid-window", title: gridWindowHelp(grid.seconds) }, ` · grid ${grid.id}: ${grid.size} points, ${grid.seconds} s simulated each (the grid window)`) : ""),
    );
  }

  function renderProgress(grid: Grid | null): void {
    if (!grid || grid.status === "complete") { progress.replaceChildren(); return; }
    const pct = Math.round(100 * grid.progress.fraction);
    const cancel = h("button", { type: "button", class: "secondary", id: "grid-cancel" }, "Cancel build");
    cancel.addEventListener("click", async () => {
      // A cancelled grid is never resumed, so ask first.
      if (!await ask(`Stop building grid ${grid.id} for good? It is never resumed; proposals then need a new grid.`, [])) return;
      if (await act(cancel, () => api.cancelGrid(grid.id), `Grid ${grid.id} cancelled`)) void tick(true);
    });
    const note = grid.status === "cancelled"
      ? h("p", { class: "error", id: "grid-cancelled" }, `Grid ${grid.id} was cancelled: this study cannot propose from it; create a study with a new grid.`)
      : null;
    progress.replaceChildren(h("div", { class: "card" },
      h("div", { class: "row spread" },
        h("label", { for: "grid-bar" }, `Grid ${grid.id} ${grid.status}: ${grid.progress.points_done} of ${grid.size} points simulated (${pct}%)`,
          grid.status === "building" ? etaText(grid.progress) : ""),
        grid.status === "building" && may("operate") ? cancel : ""),
      h("progress", { id: "grid-bar", max: 100, value: pct }),
      ...(grid.pool && !grid.pool.ok ? [h("p", { class: "error", id: "grid-pool" }, `Simulation workers: ${grid.pool.message}`)] : []),
      ...(note ? [note] : []),
      ...grid.failures.map((f) => h("p", { class: "error" }, f))));
  }

  async function renderJobs(): Promise<void> {
    const jobs = await api.jobs().catch(() => null);
    if (!jobs) return;
    const workers = (jobs.workers as { name?: string; address?: string; nthreads?: number }[] | undefined) ?? [];
    const line = (label: string, v: unknown) => h("li", {}, `${label}: ${Object.entries((v ?? {}) as Record<string, number>).map(([k, n]) => `${n} ${k}`).join(", ") || "none"}`);
    const pool = jobs.pool as PoolState | undefined;
    jobsSlot.replaceChildren(h("h2", {}, "Workers and jobs"),
      ...(pool && !pool.ok ? [h("p", { class: "error", id: "pool-alarm" }, pool.message ?? "no simulation workers")] : []),
      h("ul", {}, h("li", {}, `${workers.length} worker${workers.length === 1 ? "" : "s"}${pool?.restarts ? ` (pool restarted ${pool.restarts}×)` : ""}`),
        h("li", {}, `in flight: ${jobs.in_flight}`),
        line("grid chunks", jobs.grid_chunks), line("previews", jobs.previews),
        line("neighbourhood searches", jobs.neighbourhood_searches)));
  }

  // One refresh at a time; a request made meanwhile (forced or not) runs once more after it, so renders
  // never interleave and the last one shows the newest state.
  let running: Promise<void> | null = null;
  let again = false;
  let againForced = false;
  async function tick(force = false): Promise<void> {
    if (stopped) return;
    if (running) {
      again = true;
      againForced ||= force;
      return running;
    }
    running = (async () => {
      try {
        const r = await api.revision(id);
        if (!stopped && (force || r.revision !== revision)) {
          await refresh(r.revision, force);
          revision = r.revision; // only once the page shows it: a failed refresh is retried next tick
        }
      } catch (err) {
        if (force) toast(errorText(err), "error");
      } finally {
        running = null;
      }
      if (again && !stopped) {
        const f = againForced;
        again = againForced = false;
        await tick(f);
      }
    })();
    return running;
  }

  // The revision moves with results; a pool without workers makes none, so while the grid builds its
  // progress and the pool's state are polled as well.
  async function pollBuild(): Promise<void> {
    if (stopped || buildingGrid === null || running) return;
    const grid = await api.grid(buildingGrid).catch(() => null);
    if (grid && !stopped && !running) {
      renderProgress(grid);
      void renderJobs();
    }
  }

  await tick(true);
  const timer = window.setInterval(() => void tick(), POLL_MS);
  const buildTimer = window.setInterval(() => void pollBuild(), BUILD_POLL_MS);
  return () => {
    stopped = true;
    window.clearInterval(timer);
    window.clearInterval(buildTimer);
    plots.dispose();
    viewer.close();
    disposeCharts(cardSlot);
  };
}

/** Dispose the ECharts instances inside an element about to leave the page (the card's speed chart). */
function disposeCharts(root: Element | null): void {
  root?.querySelectorAll<HTMLElement>(".chart").forEach((el) => echarts.getInstanceByDom(el)?.dispose());
}

/** A download link; with a bearer token (signed in by pasting it) the file is fetched with it. */
function exportLink(id: number, format: "csv" | "json"): HTMLAnchorElement {
  const a = h("a", { href: `/api/v1/studies/${id}/export?format=${format}`, download: `study_${id}_trials.${format}` }, format.toUpperCase());
  a.addEventListener("click", async (e) => {
    if (!sessionStorage.getItem("dogbo.token")) return; // the session cookie goes with a plain link
    e.preventDefault();
    try {
      const text = await request<unknown>("GET", `/studies/${id}/export?format=${format}`);
      const body = typeof text === "string" ? text : JSON.stringify(text);
      const url = URL.createObjectURL(new Blob([body], { type: format === "csv" ? "text/csv" : "application/json" }));
      const link = h("a", { href: url, download: a.download });
      link.click();
      URL.revokeObjectURL(url);
    } catch (err) {
      toast(errorText(err), "error");
    }
  });
  return a;
}
