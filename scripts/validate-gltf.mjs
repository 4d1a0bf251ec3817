// Runs the Khronos glTF validator (npm package gltf-validator) on each file named and prints one JSON array:
// for each file, its path, its numbers of errors and warnings, and every message above "info".
// Exit status: 0 when no file has an error or a warning, 1 when one has, 2 when the validator is missing.
//
// The validator is looked for in $GLTF_VALIDATOR_DIR, else in .vrsm-cache/gltf-validator at the root of
// this source tree, where .ci/run (or the test that runs this script) installs it:
//   npm install --prefix .vrsm-cache/gltf-validator gltf-validator@2.0.0-dev.3.10
import { createRequire } from "node:module";
import { readFile } from "node:fs/promises";
import path from "node:path";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
const dir = process.env.GLTF_VALIDATOR_DIR ?? path.join(here, "..", ".vrsm-cache", "gltf-validator");
let validator;
try {
  validator = createRequire(path.join(dir, "package.json"))("gltf-validator");
} catch (e) {
  console.error(`gltf-validator is not installed in ${dir}: run\n` +
    `  npm install --prefix ${dir} gltf-validator@2.0.0-dev.3.10`);
  process.exit(2);
}

const reports = [];
for (const file of process.argv.slice(2)) {
  const data = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    // vrsm's exports embed their buffers; any other resource is read beside the file.
    externalResourceFunction: (uri) =>
      readFile(path.join(path.dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  });
  const issues = report.issues;
  reports.push({
    file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    // Severity 0 is an error, 1 a warning, 2 an info, 3 a hint.
    messages: issues.messages.filter((m) => m.severity <= 1),
  });
}
console.log(JSON.stringify(reports, null, 2));
process.exit(reports.some((r) => r.errors > 0 || r.warnings > 0) ? 1 : 0);
