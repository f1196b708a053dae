// The study page: header and controls, grid build progress, the trial card, the trials table, the plots,
// workers and jobs; kept live by polling the study's revision (a change shows within about a second). The
// revision says what changed, and only that is fetched again: the study, the grid, or the trials changed
// since the last one seen (never the whole export after the first load).

import { type Grid, type GridPoints, type Study, type StudyStatus, type Trial, type TrialPage, api, request } from "../api";
import { may } from "../access";
import { gridWindowHelp } from "../numbers";
import { StudyStatus as STUDY_STATUSES } from "../api-types";
import { reportHash } from "../pages/report";
import { act, ask, errorText, fmt, h, toast } from "../ui";
import { trialCard } from "./card";
import { etaText } from "./eta";
import { logMappingPanel } from "./logMapping";
import { manualTrialDialog } from "./manual";
import { Plots } from "./plots";
import { type Changes, OneAtATime, type Parts, allFell, cardKey, currentTrial, mergeTrials, parseRevision, pendingPreviews,
  trialHash, whatChanged } from "./pageState";
import { fallRiskText, parseFallRiskPercent } from "./risk";
import { newTableState, trialsTable } from "./table";
import { ViewerPanel } from "./viewer";

const POLL_MS = 1000;
const BUILD_POLL_MS = 2000;

type Meta = Awaited<ReturnType<typeof api.meta>>;

/** Trials changed after audit entry `since`, and those named (their previews were pending). */
function changedTrials(id: number, since: number, ids: number[]): Promise<TrialPage> {
  const p = new URLSearchParams({ changed_since: String(since), limit: "10000" });
  if (ids.length) p.set("ids", ids.join(","));
  return request<TrialPage>("GET", `/studies/${id}/trials?${p}`);
}

export async function renderStudy(root: HTMLElement, id: number, trialNumber: number | null = null): Promise<() => void> {
  const page = new StudyPage(id, await api.meta(), trialNumber);
  root.append(page.header, page.progress, page.stale,
    h("div", { class: "columns" }, h("div", {}, page.cardSlot, page.jobsSlot), h("div", {}, page.tableSlot)),
    // The 3-D view the page's full width: the robot needs the room more than the card's column does.
    page.viewer.element, page.plots.element, logMappingPanel(id));
  await page.refreshes.run(true);
  const timer = window.setInterval(() => void page.refreshes.run(), POLL_MS);
  const buildTimer = window.setInterval(() => void page.pollBuild(), BUILD_POLL_MS);
  return () => {
    page.stopped = true;
    window.clearInterval(timer);
    window.clearInterval(buildTimer);
    page.dispose();
  };
}

/** The page's parts and its state: what it shows (the study, grid and trials as of the revision shown) and
 * what the operator chose (the trial selected, the batch size, the table's filter and page). */
class StudyPage {
  readonly header = h("section", { id: "study-header" });
  readonly progress = h("section", { id: "grid-progress" });
  readonly cardSlot = h("div", { id: "card-slot" });
  readonly tableSlot = h("div", { id: "table-slot" });
  readonly jobsSlot = h("section", { class: "card", id: "jobs" });
  readonly stale = h("div", { id: "stale", class: "banner", hidden: true });
  readonly plots = new Plots();
  readonly viewer = new ViewerPanel();
  /** Refreshes, one at a time; one asked for meanwhile runs once more after it (pageState.OneAtATime). */
  readonly refreshes = new OneAtATime((force) => this.refreshIfChanged(force), () => this.stopped);
  stopped = false;

  private readonly tableState = newTableState();
  private selected: number | null = null;
  private revision = "";
  private gridPoints: GridPoints | null = null; // a sample of the finished grid, for the phi-against-cost plot
  private cardKey = "";
  private batch = 1; // the batch size chosen, kept across header re-renders
  private forceCard = false; // after this browser's own action the card re-renders even if it has edits
  private buildingGrid: number | null = null; // the study's grid while it builds
  private study: Study | null = null;
  private grid: Grid | null = null;
  private trials: Trial[] = [];
  private shown: Parts | null = null; // the revision the page shows

  /** `wanted`: the trial number the page's address selects (`#/studies/5/trials/12`), until the trials are in. */
  constructor(private readonly id: number, private readonly meta: Meta, private wanted: number | null = null) {}

  /** Select a trial, and put it in the page's address (a link to send a colleague), without a new history entry. */
  private select(t: Trial): void {
    this.selected = t.id;
    history.replaceState(null, "", trialHash(this.id, t.number));
    this.changed();
  }

  dispose(): void {
    this.viewer.close();
  }

  /** After this browser's own action: refresh now, and draw the card again even over unsaved edits. */
  private changed(): void {
    this.forceCard = true;
    void this.refreshes.run(true);
  }

  private async refreshIfChanged(force: boolean): Promise<void> {
    try {
      const r = await api.revision(this.id);
      if (!this.stopped && (force || r.revision !== this.revision)) {
        await this.refresh(r.revision, force);
        this.revision = r.revision; // only once the page shows it: a failed refresh is retried next tick
      }
    } catch (err) {
      if (force) toast(errorText(err), "error");
    }
  }

  // Fetch what changed between the revision shown and `next` (everything on the first load), then render.
  private async refresh(next: string, force: boolean): Promise<void> {
    const now = parseRevision(next);
    const changes = whatChanged(this.shown, now);
    const study = await this.fetch(changes);
    this.shown = now;
    if (changes.trials === "none" && !force && this.grid?.status === "building") { // only the build moved
      this.renderProgress(this.grid);
      void this.renderJobs();
      return;
    }
    await this.render(study, this.grid);
  }

  private async fetch(changes: Changes): Promise<Study> {
    const study = changes.study || !this.study ? await api.study(this.id) : this.study;
    this.study = study;
    if (study.grid_id === null) this.grid = null;
    else if (changes.grid || !this.grid) this.grid = await api.grid(study.grid_id);
    if (this.grid?.status === "complete" && !this.gridPoints) this.gridPoints = await api.gridPoints(this.grid.id, 3000).catch(() => null);
    if (changes.trials === "all") this.trials = await api.allTrials(this.id);
    else if (changes.trials === "since") {
      const changed = await changedTrials(this.id, changes.since, pendingPreviews(this.trials));
      this.trials = mergeTrials(this.trials, changed.items);
    }
    return study;
  }

  private async render(study: Study, grid: Grid | null): Promise<void> {
    this.renderHeader(study, grid);
    this.renderProgress(grid);
    this.buildingGrid = grid?.status === "building" ? grid.id : null;
    if (this.wanted !== null) {
      const named = this.trials.find((t) => t.number === this.wanted);
      if (named) this.selected = named.id;
      else toast(`This study has no trial ${this.wanted}.`, "error");
      this.wanted = null;
    }
    const current = currentTrial(this.trials, this.selected);
    this.renderCard(study, grid, current);
    this.forceCard = false;
    this.tableSlot.replaceChildren(await trialsTable(this.id, this.tableState, current?.id ?? null,
      this.meta.spaces[study.space]?.names ?? [], (t) => this.select(t), () => void this.refreshes.run(true)));
    this.plots.update(study, this.trials, this.gridPoints);
    void this.renderJobs();
  }

  private renderCard(study: Study, grid: Grid | null, current: Trial | null): void {
    const key = cardKey(current);
    if (key === this.cardKey) return;
    const oldCard = this.cardSlot.firstElementChild as HTMLElement | null;
    if (!this.forceCard && oldCard?.dataset.dirty) {
      // Never throw away what the operator is typing: say what changed and let them choose.
      this.stale.hidden = false;
      this.stale.replaceChildren(oldCard.dataset.trial === String(current?.id) ? "This trial changed in another browser. "
        : "Another trial is now current. ",
        h("button", { type: "button", class: "link", onclick: () => { this.forceCard = true; this.stale.hidden = true; void this.refreshes.run(true); } }, "Show the new state"),
        " (your unsaved text will be lost).");
      return;
    }
    this.cardKey = key;
    this.stale.hidden = true;
    const space = this.meta.spaces[study.space];
    const card = trialCard(current, {
      study, spaceLower: space.lower, spaceUpper: space.upper, units: space.units, gridSeconds: grid?.seconds ?? null, allFell: allFell(this.trials),
      onChanged: () => this.changed(), openViewer: (t: Trial, source) => void this.viewer.open(t, source),
    });
    card.addEventListener("input", () => (card.dataset.dirty = "1"));
    this.cardSlot.replaceChildren(card);
  }

  private renderHeader(study: Study, grid: Grid | null): void {
    const counts = Object.entries(study.trial_counts).map(([k, v]) => `${v} ${k}`).join(" · ") || "no trials yet";
    this.header.replaceChildren(
      h("div", { class: "row spread" },
        h("h1", {}, study.name, " ", h("span", { class: `badge ${study.status}`, id: "study-status" }, study.status)),
        // Only what this caller may do (GET /me): a viewer sees the study, not the operator's controls.
        may("operate") ? h("div", { class: "row" }, ...this.operatorControls(study)) : h("span", { class: "muted", id: "read-only" },
          may("run") ? "robot side: start, abort and score trials" : "read only")),
      h("p", { class: "muted" }, `${study.space} · kernel ${study.kernel} (${study.acquisition}, hyperparameters ${study.hyper_policy}) · profile ${study.profile}, ${study.seconds} s · ${study.cost_kind} cost · robot ${study.robot.kind}`),
      h("p", {}, h("strong", { id: "best-cost" }, `best cost ${fmt(study.best_cost)}`), ` · ${counts} · budget ${study.trial_budget} · `,
        exportLink(this.id, "csv"), " · ", exportLink(this.id, "json"), " · ",
        h("a", { href: reportHash(this.id), id: "report-link", title: "the study on one printable page: settings, best controller, history, the model's check, every trial" }, "Report"),
        grid ? h("span", { id: "grid-window", title: gridWindowHelp(grid.seconds) }, ` · grid ${grid.id}: ${grid.size} points, ${grid.seconds} s simulated each (the grid window)${grid.variants ? `, walkers also on ${grid.variants} model variants` : ", the model only"}`) : ""),
      this.fallRisk(study),
    );
  }

  /** The study's risk limit: the predicted fall a proposal may carry; an operator may change it. */
  private fallRisk(study: Study): HTMLElement | string {
    const fallRisk = study.fall_risk;
    if (typeof fallRisk !== "number") return ""; // a server from before the limit
    const line = h("p", { class: "fall-risk", id: "fall-risk", title: "A proposal whose predicted probability of falling on the robot is over this limit is shown with a warning and needs a second click to approve; the optimizer proposes one only when no candidate meets the limit." },
      "Fall risk per proposal: ", h("strong", { id: "fall-risk-value" }, fallRiskText(fallRisk)));
    if (!may("operate")) return line;
    const change = h("button", { type: "button", class: "link", id: "fall-risk-change" }, "Change…");
    change.addEventListener("click", async () => {
      const v = await ask("The fall risk a proposal may carry", [{ name: "fall_risk", type: "number",
        label: "At most this predicted fall (%; 100: no limit)", value: String(Number((100 * fallRisk).toFixed(2))), required: true }]);
      if (!v) return;
      if (await act(change, () => api.setFallRisk(this.id, parseFallRiskPercent(v.fall_risk), study.version), "Fall risk changed")) {
        void this.refreshes.run(true);
      }
    });
    line.append(change);
    return line;
  }

  /** The header's controls for an operator: how many to propose and Propose, a manual trial, the study's
   * status, copy, and a sign-in link for another browser. */
  private operatorControls(study: Study): HTMLElement[] {
    const propose = h("button", { type: "button", id: "propose" }, "Propose");
    const count = h("select", { id: "propose-count", "aria-label": "how many to propose together" },
      ...[1, 2, 3, 4, 5].map((n) => h("option", { value: String(n), selected: n === this.batch }, n === 1 ? "1 trial" : `batch of ${n}`)));
    count.addEventListener("change", () => (this.batch = Number(count.value)));
    propose.addEventListener("click", async () => {
      if (await act(propose, () => api.propose(this.id, Number(count.value)), "Proposed")) void this.refreshes.run(true);
    });
    const statusButtons = STUDY_STATUSES.filter((s) => s !== study.status).map((s) => this.statusButton(study, s));
    // Only an active study takes proposals and new trials (the server refuses them otherwise): none offered.
    const adding = study.status === "active" ? [count, propose, this.manualTrialButton(study)]
      : [h("span", { class: "muted", id: "not-active" }, `${study.status}: no proposals or new trials until resumed`)];
    return [...adding, ...statusButtons, this.copyButton(study), this.inviteButton()];
  }

  private statusButton(study: Study, s: StudyStatus): HTMLButtonElement {
    const b = h("button", { type: "button", class: "secondary", id: `status-${s}` },
      { active: study.status === "archived" ? "Restore" : "Resume", paused: "Pause", done: "Mark done", archived: "Archive…" }[s]!);
    b.addEventListener("click", async () => {
      // Archiving hides the study from the list and stops its proposals (Restore undoes it): ask first.
      if (s === "archived" && !await ask(`Archive "${study.name}"? It leaves the studies list (shown again with "show archived") and proposes nothing until restored.`, [])) return;
      if (await act(b, () => api.setStudyStatus(this.id, s, study.version))) void this.refreshes.run(true);
    });
    return b;
  }

  private copyButton(study: Study): HTMLButtonElement {
    const copy = h("button", { type: "button", class: "secondary", id: "copy-study" }, "Copy…");
    copy.addEventListener("click", async () => {
      let name = `${study.name} (copy)`;
      for (;;) { // a refused name (taken, empty) is asked again, as typed
        const v = await ask("A new study with these settings (the same grid and known controllers; no trials)",
          [{ name: "name", label: "Name of the copy", value: name, required: true }]);
        if (!v) return;
        name = v.name;
        try {
          const made = await api.copyStudy(this.id, name);
          toast(`Copied to study ${made.id}`);
          location.hash = `#/studies/${made.id}`;
          return;
        } catch (err) {
          toast(errorText(err), "error");
        }
      }
    });
    return copy;
  }

  private manualTrialButton(study: Study): HTMLButtonElement {
    const manual = h("button", { type: "button", class: "secondary", id: "manual-trial" }, "Manual trial…");
    manual.addEventListener("click", async () => {
      const space = this.meta.spaces[study.space];
      const start = space.defaults.map((v, i) => Math.min(study.safe_upper[i], Math.max(study.safe_lower[i], v)));
      const made = await manualTrialDialog(study, space, start);
      if (made) { toast(`Trial ${made.number} added`); this.selected = made.id; this.changed(); }
    });
    return manual;
  }

  private inviteButton(): HTMLButtonElement {
    const invite = h("button", { type: "button", class: "secondary", id: "invite" }, "Sign in another browser…");
    invite.addEventListener("click", async () => {
      const v = await ask("A one-time sign-in link for another browser", [
        { name: "name", label: "Who signs in with it (kept with its actions in the audit log)", value: "another browser", required: true },
        { name: "role", label: "Role: operator (approves and scores), runner (runs and scores), viewer (reads only)",
          options: ["operator", "runner", "viewer"], value: "viewer" }]);
      if (!v) return;
      await act(invite, async () => {
        const link = await api.loginLink(v.name, v.role as "operator" | "runner" | "viewer");
        showLink(`${location.origin}${link.path}`, v.name, v.role);
      });
    });
    return invite;
  }

  private renderProgress(grid: Grid | null): void {
    if (!grid || grid.status === "complete") { this.progress.replaceChildren(); return; }
    const pct = Math.round(100 * grid.progress.fraction);
    const cancel = h("button", { type: "button", class: "secondary", id: "grid-cancel" }, "Cancel build");
    cancel.addEventListener("click", async () => {
      // A cancelled grid is never resumed, so ask first.
      if (!await ask(`Stop building grid ${grid.id} for good? It is never resumed; proposals then need a new grid.`, [])) return;
      if (await act(cancel, () => api.cancelGrid(grid.id), `Grid ${grid.id} cancelled`)) void this.refreshes.run(true);
    });
    const note = grid.status === "cancelled"
      ? h("p", { class: "error", id: "grid-cancelled" }, `Grid ${grid.id} was cancelled: this study cannot propose from it; create a study with a new grid.`)
      : null;
    this.progress.replaceChildren(h("div", { class: "card" },
      h("div", { class: "row spread" },
        h("label", { for: "grid-bar" }, `Grid ${grid.id} ${grid.status}: ${grid.progress.points_done} of ${grid.size} points simulated (${pct}%)`,
          grid.status === "building" ? etaText(grid.progress) : ""),
        grid.status === "building" && may("operate") ? cancel : ""),
      h("progress", { id: "grid-bar", max: 100, value: pct }),
      ...(grid.pool && !grid.pool.ok ? [h("p", { class: "error", id: "grid-pool" }, `Simulation workers: ${grid.pool.message}`)] : []),
      ...(note ? [note] : []),
      ...grid.failures.map((f) => h("p", { class: "error" }, f))));
  }

  private async renderJobs(): Promise<void> {
    const jobs = await api.studyJobs(this.id).catch(() => null);
    if (!jobs || this.stopped) return;
    const line = (label: string, v: Record<string, number> | undefined) =>
      h("li", {}, `${label}: ${Object.entries(v ?? {}).map(([k, n]) => `${n} ${k}`).join(", ") || "none"}`);
    const { pool, workers } = jobs;
    const busy = workers.reduce((n, w) => n + w.tasks, 0);
    this.jobsSlot.replaceChildren(h("h2", {}, "Workers and jobs"),
      ...(!pool.ok ? [h("p", { class: "error", id: "pool-alarm" }, pool.message ?? "no simulation workers")] : []),
      h("p", { class: "muted", id: "pool-line" },
        `The pool, shared by every study: ${workers.length} worker${workers.length === 1 ? "" : "s"}${pool.restarts ? ` (restarted ${pool.restarts}×)` : ""}, ${jobs.in_flight} job${jobs.in_flight === 1 ? "" : "s"} in flight, ${busy} running now.`),
      h("ul", { id: "study-jobs" }, line("this study's grid chunks", jobs.grid_chunks), line("its previews", jobs.previews),
        line("its neighbourhood searches", jobs.neighbourhood_searches)));
  }

  // The revision moves with results; a pool without workers makes none, so while the grid builds its
  // progress and the pool's state are polled as well.
  async pollBuild(): Promise<void> {
    if (this.stopped || this.buildingGrid === null || this.refreshes.busy) return;
    const grid = await api.grid(this.buildingGrid).catch(() => null);
    if (grid && !this.stopped && !this.refreshes.busy) {
      this.renderProgress(grid);
      void this.renderJobs();
    }
  }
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

/** The sign-in link in a dialog that stays until closed (a toast fades before it is copied by hand), with a copy
 * button and what the link is. */
function showLink(url: string, name: string, role: string): void {
  const field = h("input", { id: "invite-link", readonly: true, value: url, "aria-label": "sign-in link" }) as HTMLInputElement;
  const copy = h("button", { type: "button", id: "invite-copy" }, "Copy");
  const close = h("button", { type: "button", class: "secondary" }, "Close");
  const dialog = h("dialog", { id: "invite-dialog" }, h("div", { class: "stack" },
    h("h3", {}, `Sign-in link for ${name} (${role})`),
    h("p", { class: "muted" }, "Open it once in the other browser within 30 minutes; it signs that browser in and then no longer works."),
    field, h("div", { class: "row" }, copy, close)));
  copy.addEventListener("click", async () => {
    field.select();
    const done = await navigator.clipboard?.writeText(url).then(() => true, () => false);
    copy.textContent = done ? "Copied" : "Select and copy it";
  });
  close.addEventListener("click", () => dialog.close());
  dialog.addEventListener("close", () => dialog.remove());
  document.body.append(dialog);
  dialog.showModal();
  field.select();
}
