// The cup layout in 3-D: the job's layout.glb (part and cups, in mm) in three.js with orbit
// controls. three.js is vendored in /static/vendor (frontend/vendor.mjs) and imported through the
// page's import map; this module is loaded only when the 3-D view is first opened.

import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

/** Shows the GLB at `url` in `container`; resolves with {meshes, triangles} once it is drawn.
 *  Call the returned object's dispose() before showing another. */
export async function showLayout(container, url) {
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const width = container.clientWidth || 600;
  const height = Math.max(280, Math.min(520, Math.round(width * 0.62)));
  renderer.setSize(width, height);
  renderer.setClearColor(0xf4f6f8);
  container.replaceChildren(renderer.domElement);
  renderer.domElement.setAttribute('role', 'img');
  renderer.domElement.setAttribute('aria-label', 'The part with the placed suction cups');

  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, width / height, 1, 1e6);
  const controls = new OrbitControls(camera, renderer.domElement);
  // drawn on demand (a change of the view, a resize), not 60 times a second: software WebGL on a
  // small machine would spend a core on a picture that does not move
  controls.listenToKeyEvents(container);

  const response = await fetch(url);
  if (!response.ok) {
    renderer.dispose();
    let detail = `the service answered ${response.status}`;
    try { detail = (await response.json()).detail || detail; } catch (e) { /* not a problem document */ }
    throw new Error(detail);
  }
  const gltf = await new GLTFLoader().parseAsync(await response.arrayBuffer(), '');
  scene.add(gltf.scene);
  let meshes = 0;
  let triangles = 0;
  gltf.scene.traverse((node) => {
    if (node.isMesh) {
      meshes += 1;
      const g = node.geometry;
      triangles += (g.index ? g.index.count : g.attributes.position.count) / 3;
      node.material.side = THREE.DoubleSide;
    }
  });
  // frame the whole scene
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const size = box.getSize(new THREE.Vector3()).length();
  const centre = box.getCenter(new THREE.Vector3());
  controls.target.copy(centre);
  camera.position.copy(centre).add(new THREE.Vector3(0.35, -0.9, 0.75).normalize().multiplyScalar(size * 1.35));
  camera.near = size / 1000;
  camera.far = size * 20;
  camera.updateProjectionMatrix();
  sun.position.copy(camera.position);
  controls.update();

  const draw = () => renderer.render(scene, camera);
  controls.addEventListener('change', draw);
  draw();
  const resize = new ResizeObserver(() => {
    const w = container.clientWidth;
    if (!w) return;
    const h = Math.max(280, Math.min(520, Math.round(w * 0.62)));
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    draw();
  });
  resize.observe(container);
  return {
    meshes, triangles,
    dispose() { resize.disconnect(); controls.removeEventListener('change', draw); controls.dispose(); renderer.dispose(); },
  };
}
