// The API docs page (/docs) loads Swagger UI from the server itself, not a CDN: a lab network may have no
// internet. Copies the files it needs from swagger-ui-dist into dist/api-docs (served at /api-docs).
import { copyFileSync, mkdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const source = join(here, "..", "node_modules", "swagger-ui-dist");
const target = join(here, "..", "dist", "api-docs");
mkdirSync(target, { recursive: true });
for (const name of ["swagger-ui-bundle.js", "swagger-ui.css", "favicon-32x32.png", "oauth2-redirect.html"]) {
  copyFileSync(join(source, name), join(target, name));
}
