// Run the Khronos glTF-Validator on each file named on the command line.
// Prints one JSON array to stdout: per file {path, numErrors, numWarnings,
// numInfos, numHints, messages: [{code, severity, pointer, message}]}.
// Severity: 0 error, 1 warning, 2 information, 3 hint (the validator's own scale).
import fs from "node:fs";
import path from "node:path";
import validator from "gltf-validator";

async function validate(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0, // no limit
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        const full = path.resolve(path.dirname(file), decodeURIComponent(uri));
        fs.readFile(full, (err, data) => (err ? reject(err.toString()) : resolve(new Uint8Array(data))));
      }),
  });
  const issues = report.issues;
  return {
    path: file,
    numErrors: issues.numErrors,
    numWarnings: issues.numWarnings,
    numInfos: issues.numInfos,
    numHints: issues.numHints,
    messages: issues.messages.map((m) => ({
      code: m.code, severity: m.severity, pointer: m.pointer ?? null, message: m.message,
    })),
  };
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: node validate.mjs FILE.glb|FILE.gltf ...");
  process.exit(2);
}
const results = [];
for (const f of files) {
  try {
    results.push(await validate(f));
  } catch (err) {
    results.push({ path: f, numErrors: 1, numWarnings: 0, numInfos: 0, numHints: 0,
      messages: [{ code: "VALIDATOR_FAILED", severity: 0, pointer: null, message: String(err) }] });
  }
}
process.stdout.write(JSON.stringify(results) + "\n");
