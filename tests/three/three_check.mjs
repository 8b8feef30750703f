// Plays rigcast's glTF outputs in three.js (GLTFLoader, AnimationMixer) in headless Chromium and
// checks what three.js applies (morphTargetInfluences, bone rotations) against the values the
// file holds, at key times and half-way between keys; saves a screenshot of each file's face at
// its widest frame. Prints one JSON line per file; exits 1 when any value is off by more than
// the tolerance.
// Usage: node three_check.mjs --chromium PATH --modules NODE_MODULES --shots DIR
//          [--tolerance 1e-4] [--root DIR] [--inputs-may-be-static 1] FILE...
// NODE_MODULES holds three and puppeteer-core; screenshots of files under DIR are named by their
// path below it; with --inputs-may-be-static, files another program wrote (test inputs) need only
// load.
import fs from 'node:fs';
import http from 'node:http';
import {createRequire} from 'node:module';
import path from 'node:path';

const args = process.argv.slice(2);
const opt = {tolerance: 1e-4};
const files = [];
for (let i = 0; i < args.length; ++i) {
  if (args[i].startsWith('--')) opt[args[i].slice(2)] = args[++i];
  else files.push(path.resolve(args[i]));
}
const tolerance = Number(opt.tolerance);
const require = createRequire(path.join(path.resolve(opt.modules), 'noop.js'));
const puppeteer = require('puppeteer-core');

const page_html = `<!doctype html><html><body style="margin:0">
<canvas id="c" width="640" height="480"></canvas>
<script type="importmap">{"imports": {"three": "/three/build/three.module.js",
  "three/addons/": "/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import {GLTFLoader} from 'three/addons/loaders/GLTFLoader.js';
import {MeshoptDecoder} from 'three/addons/libs/meshopt_decoder.module.js';
import {KTX2Loader} from 'three/addons/loaders/KTX2Loader.js';

// One renderer for every file; KHR_texture_basisu textures go through KTX2Loader, as a three.js
// app that loads such characters sets it up.
const canvas = document.getElementById('c');
const renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
const ktx2 = new KTX2Loader().setTranscoderPath('/three/examples/jsm/libs/basis/')
    .detectSupport(renderer);

async function accessor(parser, i) {
  const a = await parser.getDependency('accessor', i);
  const out = Array.from(a.array);
  if (a.normalized) {  // as glTF defines normalized integers
    const max = {1: 127, 2: 32767}[a.array.BYTES_PER_ELEMENT] || 1;
    const umax = {1: 255, 2: 65535}[a.array.BYTES_PER_ELEMENT] || 1;
    const signed = a.array instanceof Int8Array || a.array instanceof Int16Array;
    return out.map((v) => (signed ? Math.max(v / max, -1) : v / umax));
  }
  return out;
}

function meshes_of(obj) {
  const out = [];
  // Meshes, and point or line primitives (glTF modes 0-3), which three.js morphs alike.
  obj.traverse((o) => {
    if ((o.isMesh || o.isPoints || o.isLine) && o.morphTargetInfluences) out.push(o);
  });
  return out;
}

window.check = async (url) => {
  const loader = new GLTFLoader();
  loader.setMeshoptDecoder(MeshoptDecoder);
  loader.setKTX2Loader(ktx2);
  const gltf = await loader.loadAsync(url);
  const json = gltf.parser.json;
  const result = {clips: 0, checks: 0, worst_weight: 0, worst_rotation: 0, widest: null,
                  generator: (json.asset || {}).generator || ''};
  let widest = {score: -1};
  for (let a = 0; a < (json.animations || []).length; ++a) {
    const anim = json.animations[a];
    const clip = gltf.animations[a];
    const mixer = new THREE.AnimationMixer(gltf.scene);
    const action = mixer.clipAction(clip);
    // Played once and held: at the last key a repeating action would wrap to the first.
    action.setLoop(THREE.LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
    ++result.clips;

    for (const ch of anim.channels) {
      const path = ch.target.path;
      if (path !== 'weights' && path !== 'rotation') continue;
      const sampler = anim.samplers[ch.sampler];
      const times = await accessor(gltf.parser, sampler.input);
      const values = await accessor(gltf.parser, sampler.output);
      // The object three.js animates: the one of that name in the scene (the loader may have
      // cloned the node it parsed).
      const parsed = await gltf.parser.getDependency('node', ch.target.node);
      const node = gltf.scene.getObjectByName(parsed.name) || parsed;
      const width = values.length / times.length;
      const keys = [];
      const step = Math.max(1, Math.floor(times.length / 12));
      for (let k = 0; k < times.length; k += step) keys.push(k);
      keys.push(times.length - 1);
      for (const k of keys) {
        for (const half of [0, 0.5]) {
          if (half && k + 1 >= times.length) continue;
          const t = times[k] + half * (half ? times[k + 1] - times[k] : 0);
          action.reset().play();  // a once-played action pauses at its end: start it afresh
          mixer.setTime(t);
          const at = (j) => values[k * width + j];
          const next = (j) => values[(k + 1) * width + j];
          if (path === 'weights') {
            let score = 0;
            // The widest frame: the most jawOpen where the rig has one, else the most weight.
            const dict = (meshes_of(node)[0] || {}).morphTargetDictionary || {};
            const jaw = Object.keys(dict).find((n) => /jaw_?open/i.test(n));
            for (const mesh of meshes_of(node)) {
              for (let j = 0; j < width; ++j) {
                const want = half ? 0.5 * (at(j) + next(j)) : at(j);
                const got = mesh.morphTargetInfluences[j];
                result.worst_weight = Math.max(result.worst_weight, Math.abs(got - want));
                ++result.checks;
                score += jaw === undefined || dict[jaw] === j ? Math.abs(want) : 0;
              }
            }

          } else {
            const q0 = new THREE.Quaternion(at(0), at(1), at(2), at(3));
            const want = half ? q0.clone().slerp(new THREE.Quaternion(next(0), next(1), next(2),
                                                                   next(3)), 0.5) : q0;
            const q = node.quaternion.clone();
            if (q.dot(want) < 0) q.set(-q.x, -q.y, -q.z, -q.w);
            const diff = Math.max(Math.abs(q.x - want.x), Math.abs(q.y - want.y),
                                  Math.abs(q.z - want.z), Math.abs(q.w - want.w));
            result.worst_rotation = Math.max(result.worst_rotation, diff);
            result.rotation_checks = (result.rotation_checks || 0) + 1;
            ++result.checks;
          }
        }
      }
    }
    // The widest frame over every key: the most jawOpen (weight) or jaw turn (a jaw joint's
    // rotation away from its first key), else the most weight.
    for (const ch of anim.channels) {
      const sampler = anim.samplers[ch.sampler];
      const times = await accessor(gltf.parser, sampler.input);
      const values = await accessor(gltf.parser, sampler.output);
      const node = await gltf.parser.getDependency('node', ch.target.node);
      const width = values.length / times.length;
      let pick = null;
      if (ch.target.path === 'weights') {
        const dict = (meshes_of(node)[0] || {}).morphTargetDictionary || {};
        const jaw = Object.keys(dict).find((n) => /jaw_?open/i.test(n));
        pick = (k) => {
          if (jaw !== undefined) return values[k * width + dict[jaw]];
          let sum = 0;
          for (let j = 0; j < width; ++j) sum += Math.abs(values[k * width + j]);
          return sum / width;
        };
      } else if (ch.target.path === 'rotation' && /jaw/i.test(node.name)) {
        const q0 = new THREE.Quaternion().fromArray(values, 0);
        pick = (k) => q0.angleTo(new THREE.Quaternion().fromArray(values, 4 * k));
      }
      if (!pick) continue;
      for (let k = 0; k < times.length; ++k) {
        const score = pick(k);
        if (score > widest.score) widest = {score, anim: a, time: times[k]};
      }
    }
    mixer.stopAllAction();
    mixer.uncacheRoot(gltf.scene);
  }
  // The face at the widest frame, framed on the morphing mesh.
  if (widest.score >= 0) {
    const mixer = new THREE.AnimationMixer(gltf.scene);
    const hold = mixer.clipAction(gltf.animations[widest.anim]);
    hold.setLoop(THREE.LoopOnce, 1);
    hold.clampWhenFinished = true;
    hold.play();
    mixer.setTime(widest.time);
    result.widest = {clip: gltf.animations[widest.anim].name, time: widest.time};
  }
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x202020);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.0));
  const sun = new THREE.DirectionalLight(0xffffff, 2.0);
  sun.position.set(1, 2, 3);
  scene.add(sun);
  scene.add(gltf.scene);
  gltf.scene.updateMatrixWorld(true);
  // Framed on what the morph targets move (the face), seen from +Z (glTF's front).
  gltf.scene.traverse((o) => { if (o.isSkinnedMesh) o.skeleton.update(); });
  const box = new THREE.Box3();
  const v = new THREE.Vector3();
  // "Moves": by 5% of the largest delta, so exporters' float dust on the body does not count.
  const moved = (m, i) => Math.abs(m.getX(i)) + Math.abs(m.getY(i)) + Math.abs(m.getZ(i));
  let largest = 0;
  for (const mesh of meshes_of(gltf.scene))
    for (const m of mesh.geometry.morphAttributes.position || [])
      for (let i = 0; i < m.count; ++i) largest = Math.max(largest, moved(m, i));
  for (const mesh of meshes_of(gltf.scene)) {
    if (!mesh.isMesh) continue;  // getVertexPosition poses meshes only
    const pos = mesh.geometry.attributes.position;
    const morphs = mesh.geometry.morphAttributes.position || [];
    for (let i = 0; i < pos.count; ++i) {
      if (!morphs.some((m) => moved(m, i) > 0.05 * largest)) continue;
      // Posed (skin and morphs) in the mesh's space, then world.
      box.expandByPoint(mesh.getVertexPosition(i, v).applyMatrix4(mesh.matrixWorld));
    }
  }
  if (box.isEmpty()) box.setFromObject(gltf.scene);
  const size = box.getSize(new THREE.Vector3()), look = box.getCenter(new THREE.Vector3());
  const span = 1.3 * Math.max(size.x, size.y);
  const camera = new THREE.PerspectiveCamera(30, 640 / 480, span / 100, span * 100);
  camera.position.set(look.x, look.y, look.z + 2.2 * span);
  camera.lookAt(look);
  renderer.render(scene, camera);
  result.png = canvas.toDataURL('image/png');
  result.webgl = renderer.getContext() ? renderer.capabilities.isWebGL2 ? 'webgl2' : 'webgl1' : '';
  return result;
};
window.ready = true;
</script></body></html>`;

const three_dir = path.join(path.resolve(opt.modules), 'three');
const server = http.createServer((req, res) => {
  const url = decodeURIComponent(req.url.split('?')[0]);
  let file = null;
  if (url === '/') {
    res.writeHead(200, {'Content-Type': 'text/html'});
    return res.end(page_html);
  }
  if (url.startsWith('/three/')) file = path.join(three_dir, url.slice(7));
  if (url.startsWith('/file/')) {
    const [index, ...rest] = url.slice(6).split('/');
    const base = files[Number(index)];
    file = rest.length ? path.join(path.dirname(base), ...rest) : base;
  }
  if (!file || !fs.existsSync(file) || fs.statSync(file).isDirectory()) {
    res.writeHead(404);
    return res.end();
  }
  const type = file.endsWith('.js') ? 'text/javascript' : 'application/octet-stream';
  res.writeHead(200, {'Content-Type': type});
  fs.createReadStream(file).pipe(res);
});
await new Promise((r) => server.listen(0, '127.0.0.1', r));
const port = server.address().port;

const browser = await puppeteer.launch({
  executablePath: opt.chromium,
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
         '--ignore-gpu-blocklist'],
});
let failed = false;
try {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`http://127.0.0.1:${port}/`);
  await page.waitForFunction('window.ready === true', {timeout: 30000});
  fs.mkdirSync(opt.shots, {recursive: true});
  for (let i = 0; i < files.length; ++i) {
    // A .gltf's buffers are fetched relative to it: /file/<i>/<name>.
    const url = files[i].endsWith('.gltf') ? `/file/${i}/${path.basename(files[i])}` : `/file/${i}`;
    let r;
    try {
      r = await page.evaluate((u) => window.check(u), url);
    } catch (e) {
      console.log(JSON.stringify({file: files[i], error: String(e).slice(0, 300), errors}));
      failed = true;
      continue;
    }
    // Named by the path under --root (a kept test output: <suite>.<test>/<file>), else the file.
    const name = opt.root ? path.relative(path.resolve(opt.root), files[i]).split(path.sep).join('.')
                          : path.basename(files[i]);
    const shot = path.join(opt.shots, name.replace(/\.(glb|gltf)$/, '') + '.png');
    fs.writeFileSync(shot, Buffer.from(r.png.split(',')[1], 'base64'));
    delete r.png;
    r.file = files[i];
    r.screenshot = shot;
    // A file without animations passes by loading when it is not rigcast's (a character a test
    // wrote as input); everything rigcast writes is animated and must play.
    const input = r.clips === 0 && opt['inputs-may-be-static'] && !r.generator.startsWith('rigcast');
    r.ok = input || (r.clips > 0 && r.checks > 0 && r.worst_weight <= tolerance &&
                     r.worst_rotation <= tolerance);
    if (!r.ok) failed = true;
    console.log(JSON.stringify(r));
  }
} finally {
  await browser.close();
  server.close();
}
process.exit(failed ? 1 : 0);
