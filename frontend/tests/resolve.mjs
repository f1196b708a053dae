// A module-resolution hook for the compiled tests: the sources import each other without an extension (as
// Vite resolves them); Node's ESM loader needs the file's name, so a relative import is retried with ".js".
export async function resolve(specifier, context, next) {
  try {
    return await next(specifier, context);
  } catch (err) {
    if (err?.code !== "ERR_MODULE_NOT_FOUND" || !/^\.\.?\//.test(specifier) || specifier.endsWith(".js")) throw err;
    return next(`${specifier}.js`, context);
  }
}
