// Opens the 3-D replay (the viser server the backend runs) for a trial's preview or robot run.

import { type Trial, request } from "../api";
import { errorText, toast } from "../ui";

export async function openViewer(trial: Trial, source: "preview" | "robot"): Promise<void> {
  try {
    const r = await request<{ url: string }>("POST", `/trials/${trial.id}/viewer?source=${source}`);
    window.open(r.url, "dogbo-3d");
  } catch (err) {
    toast(errorText(err), "error");
  }
}
