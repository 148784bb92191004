// Runs the Khronos glTF-Validator on each file given and prints one JSON line per file:
// {"file", "errors", "warnings", "infos", "hints", "messages": [the first errors]}.
// External resources (a .gltf's .bin) are read from beside the file, so they are validated too.
import { readFile } from "node:fs/promises";
import { dirname, join } from "node:path";
import validator from "gltf-validator";

for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: file,
    maxIssues: 0,
    externalResourceFunction: async (uri) =>
      new Uint8Array(await readFile(join(dirname(file), decodeURIComponent(uri)))),
  });
  const issues = report.issues;
  const errors = issues.messages.filter((m) => m.severity === 0);
  console.log(
    JSON.stringify({
      file,
      errors: issues.numErrors,
      warnings: issues.numWarnings,
      infos: issues.numInfos,
      hints: issues.numHints,
      resources: (report.info?.resources ?? []).map((r) => r.uri ?? r.pointer),
      messages: errors.slice(0, 10).map((m) => `${m.code} at ${m.pointer}: ${m.message}`),
      warningMessages: issues.messages
        .filter((m) => m.severity === 1)
        .slice(0, 10)
        .map((m) => `${m.code} at ${m.pointer}: ${m.message}`),
    }),
  );
}
