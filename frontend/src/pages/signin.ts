import { api, setToken } from "../api";
import { errorText, h } from "../ui";

export function renderSignIn(root: HTMLElement, onSignedIn: () => void): void {
  const input = h("input", { id: "token", type: "password", autocomplete: "off", required: true });
  const error = h("p", { class: "error", role: "alert" });
  const form = h(
    "form",
    { class: "card narrow stack" },
    h("h2", {}, "Sign in"),
    h("p", {}, "Open the sign-in link that ", h("code", {}, "dogbo serve"), " printed, or paste an API token."),
    h("label", { for: "token" }, "API token"),
    input,
    h("button", { type: "submit" }, "Sign in"),
    error,
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    setToken(input.value.trim());
    try {
      await api.me();
      onSignedIn();
    } catch (err) {
      setToken(null);
      error.textContent = errorText(err);
    }
  });
  root.append(form);
  input.focus();
}
