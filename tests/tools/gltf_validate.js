// Validates glTF/GLB files with the Khronos glTF validator (npm gltf-validator) and prints one
// JSON object per file: {file, errors, warnings, infos, messages: [{code, severity, pointer}]}.
// Usage: node gltf_validate.js FILE... (NODE_PATH must reach the gltf-validator package)
'use strict';
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

async function validate(file) {
  const data = new Uint8Array(fs.readFileSync(file));
  const dir = path.dirname(file);
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    maxIssues: 1000,
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      try {
        resolve(new Uint8Array(fs.readFileSync(path.join(dir, decodeURIComponent(uri)))));
      } catch (e) {
        reject(e.toString());
      }
    }),
  });
  const issues = report.issues;
  return {
    file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    messages: issues.messages.map((m) => ({code: m.code, severity: m.severity, pointer: m.pointer,
                                           message: m.message})),
  };
}

(async () => {
  let failed = false;
  for (const f of process.argv.slice(2)) {
    try {
      console.log(JSON.stringify(await validate(f)));
    } catch (e) {
      console.log(JSON.stringify({file: f, errors: -1, fatal: String(e)}));
      failed = true;
    }
  }
  process.exit(failed ? 1 : 0);
})();
