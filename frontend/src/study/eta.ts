// A grid build's time left, from the rate of its last chunks (GET /grids/{id}: progress.points_per_s, eta_s).

import { h } from "../ui";

interface BuildRate { points_per_s?: number | null; eta_s?: number | null }

export function duration(seconds: number): string {
  if (seconds < 60) return `${Math.max(1, Math.round(seconds))} s`;
  const min = Math.round(seconds / 60);
  return min < 60 ? `${min} min` : `${Math.floor(min / 60)} h ${min % 60} min`;
}

/** " · about 4 min left (12.5 points/s)" while the build has a rate; "" before two chunks have finished. */
export function etaText(progress: object): HTMLElement | string {
  const p = progress as BuildRate;
  if (p.eta_s == null || !p.points_per_s) return "";
  const rate = p.points_per_s >= 10 ? p.points_per_s.toFixed(0) : p.points_per_s.toPrecision(2);
  return h("span", { id: "grid-eta" }, ` · about ${duration(p.eta_s)} left (${rate} points/s)`);
}
