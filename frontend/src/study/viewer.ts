// Opens the 3-D replay (the viser server the backend runs) for a trial.

import { type Study, type Trial, request } from "../api";
import { errorText, toast } from "../ui";

export async function openViewer(trial: Trial, _study: Study): Promise<void> {
  try {
    const r = await request<{ url: string }>("POST", `/trials/${trial.id}/viewer`);
    window.open(r.url, "dogbo-3d");
  } catch (err) {
    toast(errorText(err), "error");
  }
}
