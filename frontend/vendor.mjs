// Copies the pinned third-party files the configurator needs out of node_modules (after `npm ci`)
// into the Python package (service/static/vendor/: three.js, served with the page) and the browser
// tests (tests/browser/vendor/: axe-core), and writes vendor-manifest.json: each file's package,
// version and sha256. tests/browser/test_vendor.py checks the copies against the manifest and the
// manifest against package-lock.json, so a changed pin without a new copy (or a hand-edited copy)
// fails the suite. Run: cd frontend && npm ci && npm run vendor
import { createHash } from 'node:crypto';
import { copyFileSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, '..');

// [package, file inside the package, destination relative to the repository]; three.module.js
// imports three.core.js, GLTFLoader imports the two utils (each imports only 'three')
const FILES = [
  ['three', 'LICENSE', 'service/static/vendor/three/LICENSE'],
  ['three', 'build/three.module.js', 'service/static/vendor/three/build/three.module.js'],
  ['three', 'build/three.core.js', 'service/static/vendor/three/build/three.core.js'],
  ['three', 'examples/jsm/loaders/GLTFLoader.js', 'service/static/vendor/three/examples/jsm/loaders/GLTFLoader.js'],
  ['three', 'examples/jsm/controls/OrbitControls.js', 'service/static/vendor/three/examples/jsm/controls/OrbitControls.js'],
  ['three', 'examples/jsm/utils/BufferGeometryUtils.js', 'service/static/vendor/three/examples/jsm/utils/BufferGeometryUtils.js'],
  ['three', 'examples/jsm/utils/SkeletonUtils.js', 'service/static/vendor/three/examples/jsm/utils/SkeletonUtils.js'],
  ['axe-core', 'LICENSE', 'tests/browser/vendor/axe-core/LICENSE'],
  ['axe-core', 'axe.min.js', 'tests/browser/vendor/axe-core/axe.min.js'],
];

rmSync(join(root, 'service/static/vendor'), { recursive: true, force: true });
rmSync(join(root, 'tests/browser/vendor'), { recursive: true, force: true });
const manifest = { generated_by: 'frontend/vendor.mjs', files: {} };
for (const [pkg, file, dest] of FILES) {
  const source = join(here, 'node_modules', pkg, file);
  const version = JSON.parse(readFileSync(join(here, 'node_modules', pkg, 'package.json'), 'utf8')).version;
  mkdirSync(dirname(join(root, dest)), { recursive: true });
  copyFileSync(source, join(root, dest));
  const sha256 = createHash('sha256').update(readFileSync(join(root, dest))).digest('hex');
  manifest.files[dest] = { package: pkg, version, source: file, sha256 };
}
writeFileSync(join(here, 'vendor-manifest.json'), JSON.stringify(manifest, null, 2) + '\n');
console.log(`copied ${FILES.length} files; frontend/vendor-manifest.json written`);
