// The study page's logic, apart from the DOM: what a new revision says changed (and so what to fetch again),
// the trials merged with those fetched, which trial the card shows, and one refresh at a time.

import type { Trial } from "../api";

/** The order in which an unselected card picks its trial: the oldest running one, else approved, else proposed. */
const ACTIVE = ["running", "approved", "proposed"];

/** The parts of a study revision: `{last audit entry}.{finished previews}.{finished chunks}.{grid status}.{version}`. */
export interface Parts { last: number; previews: string; chunks: string; gridStatus: string; version: string }

export function parseRevision(revision: string): Parts | null {
  const [last, previews, chunks, gridStatus, version] = revision.split(".");
  return version === undefined || !/^\d+$/.test(last) ? null : { last: Number(last), previews, chunks, gridStatus, version };
}

/** What to fetch again between the revision shown (`was`) and the new one (`now`); everything when either is
 * unknown (the first load, or a revision that does not parse). */
export interface Changes {
  study: boolean;
  grid: boolean;
  /** "all": the whole export; "since": the trials changed after audit entry `since`, and those with a pending preview. */
  trials: "all" | "since" | "none";
  since: number;
}

export function whatChanged(was: Parts | null, now: Parts | null): Changes {
  if (was === null || now === null) return { study: true, grid: true, trials: "all", since: 0 };
  return {
    study: now.last !== was.last || now.version !== was.version,
    grid: now.chunks !== was.chunks || now.gridStatus !== was.gridStatus,
    trials: now.last !== was.last || now.previews !== was.previews ? "since" : "none",
    since: was.last,
  };
}

/** The trials whose previews were still running: fetched again with the changed ones. */
export function pendingPreviews(trials: Trial[]): number[] {
  return trials.filter((t) => t.preview_status === "pending").map((t) => t.id);
}

/** `trials` with each of `changed` put in its place (or added), in trial-number order. */
export function mergeTrials(trials: Trial[], changed: Trial[]): Trial[] {
  const byId = new Map(trials.map((t) => [t.id, t]));
  for (const t of changed) byId.set(t.id, t);
  return [...byId.values()].sort((a, b) => a.number - b.number);
}

/** The card's trial: the one selected in the table, else the oldest active one by ACTIVE's order, else none. */
export function currentTrial(trials: Trial[], selected: number | null): Trial | null {
  return (selected !== null ? trials.find((t) => t.id === selected) : undefined)
    ?? ACTIVE.map((s) => trials.filter((t) => t.status === s).sort((a, b) => a.number - b.number)[0]).find(Boolean) ?? null;
}

/** What the card shows of its trial: a new key means the card is drawn again. */
export function cardKey(trial: Trial | null): string {
  if (!trial) return "none";
  const search = (trial.proposal.neighbourhood as { status?: string } | undefined)?.status ?? "";
  // The walk prediction moves when the preview is folded in (and the card's warning and Approve with it).
  const walk = (trial.proposal.walk as { probability?: number; preview?: string | null } | undefined);
  const walkKey = walk ? `.${walk.probability}.${walk.preview ?? ""}` : "";
  return `${trial.id}.${trial.version}.${trial.notes_version}.${trial.preview_status}.${search}${walkKey}`;
}

/** The number of completed trials if every one of them fell, else 0 (the card's "all fell so far" warning). */
export function allFell(trials: Trial[]): number {
  const done = trials.filter((t) => t.status === "completed");
  return done.length && done.every((t) => t.fell) ? done.length : 0;
}

/** Runs `work` one call at a time: a call made while one runs (forced or not) runs it once more afterwards,
 * forced if any of those calls was, so runs never interleave and the last one sees the newest state. */
export class OneAtATime {
  private running: Promise<void> | null = null;
  private again = false;
  private againForced = false;

  constructor(private readonly work: (force: boolean) => Promise<void>, private readonly stopped: () => boolean) {}

  get busy(): boolean {
    return this.running !== null;
  }

  run(force = false): Promise<void> {
    if (this.stopped()) return Promise.resolve();
    if (this.running) {
      this.again = true;
      this.againForced ||= force;
      return this.running;
    }
    this.running = (async () => {
      try {
        await this.work(force);
      } finally {
        this.running = null;
      }
      if (this.again && !this.stopped()) {
        const f = this.againForced;
        this.again = this.againForced = false;
        await this.run(f);
      }
    })();
    return this.running;
  }
}

/** The study page's address: `#/studies/5`, or `#/studies/5/trials/12` with trial number 12 selected (a link
 * to send a colleague). */
export function studyRoute(hash: string): { study: number; trial: number | null } | null {
  const m = hash.match(/^#\/studies\/(\d+)(?:\/trials\/(\d+))?(?:[/?].*)?$/);
  return m ? { study: Number(m[1]), trial: m[2] === undefined ? null : Number(m[2]) } : null;
}

export function trialHash(study: number, trialNumber: number | null): string {
  return trialNumber === null ? `#/studies/${study}` : `#/studies/${study}/trials/${trialNumber}`;
}
