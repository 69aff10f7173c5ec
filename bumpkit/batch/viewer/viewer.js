// The review page's 3D view of one GLB (bumpkit/batch/review.py): three.js, shipped with bumpkit
// (three/VERSION.md), loaded from files next to the page. One viewer at a time; it draws only
// when something changes (orbit, a toggle), at a fixed size and pixel ratio, without
// antialiasing or animation, so the same file gives the same pixels.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { VertexNormalsHelper } from 'three/addons/helpers/VertexNormalsHelper.js';
import { VertexTangentsHelper } from 'three/addons/helpers/VertexTangentsHelper.js';

const WIDTH = 480, HEIGHT = 360, FOV = 35;

function checkerTexture() {
  // 8 x 8 squares over the unit square, with a red corner square at UV (0, 0) to show orientation
  const n = 8, px = 64, canvas = document.createElement('canvas');
  canvas.width = canvas.height = n * px;
  const g = canvas.getContext('2d');
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      g.fillStyle = (i + j) % 2 ? '#202020' : '#e0e0e0';
      g.fillRect(i * px, j * px, px, px);
    }
  }
  g.fillStyle = '#d02020';
  g.fillRect(0, 0, px, px);
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  tex.flipY = false;  // glTF's UV origin is the image's top-left
  tex.wrapS = tex.wrapT = THREE.RepeatWrapping;
  return tex;
}

export function createViewer(container, form) {
  const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(WIDTH, HEIGHT);
  container.replaceChildren(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x333333);
  const camera = new THREE.PerspectiveCamera(FOV, WIDTH / HEIGHT, 0.01, 100);
  scene.add(camera);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.2));
  const key = new THREE.DirectionalLight(0xffffff, 2.0);
  key.position.set(0.5, 0.8, 1.0);  // follows the camera: the lit side is the seen side
  camera.add(key);
  const controls = new OrbitControls(camera, renderer.domElement);
  const checker = checkerTexture();
  const materials = [];  // {material, normalMap, map}
  const helpers = new THREE.Group();
  helpers.visible = false;
  scene.add(helpers);
  let root = null;

  const render = () => renderer.render(scene, camera);
  controls.addEventListener('change', render);

  function applyToggles() {
    const on = (name) => Boolean(form.elements[name] && form.elements[name].checked);
    for (const m of materials) {
      m.material.normalMap = on('normalmap') ? m.normalMap : null;
      m.material.map = on('checker') ? checker : m.map;
      m.material.wireframe = on('wireframe');
      m.material.needsUpdate = true;
    }
    helpers.visible = on('frames');
    render();
  }
  form.addEventListener('change', applyToggles);

  async function load(url) {
    const gltf = await new GLTFLoader().loadAsync(url);
    root = gltf.scene;
    scene.add(root);
    root.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(root);
    const center = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-6);
    let triangles = 0, withTangents = 0, meshes = 0, normalMaps = 0;
    root.traverse((obj) => {
      if (!obj.isMesh) return;
      meshes++;
      const geo = obj.geometry;
      triangles += (geo.index ? geo.index.count : geo.attributes.position.count) / 3;
      for (const material of Array.isArray(obj.material) ? obj.material : [obj.material]) {
        if (!materials.some((m) => m.material === material)) {
          materials.push({ material, normalMap: material.normalMap || null, map: material.map || null });
          normalMaps += material.normalMap ? 1 : 0;
        }
      }
      if (geo.attributes.tangent) {
        withTangents++;
        helpers.add(new VertexTangentsHelper(obj, radius * 0.03, 0xff3030));
      }
      if (geo.attributes.normal) helpers.add(new VertexNormalsHelper(obj, radius * 0.03, 0x3060ff));
    });
    const frames = form.elements.frames;
    if (frames) frames.disabled = withTangents === 0;
    const dist = radius / Math.sin(THREE.MathUtils.degToRad(FOV / 2)) * 1.05;
    camera.near = dist / 100;
    camera.far = dist * 10;
    camera.position.copy(center).add(new THREE.Vector3(0.35, 0.25, 1).normalize().multiplyScalar(dist));
    camera.updateProjectionMatrix();
    controls.target.copy(center);
    controls.update();
    applyToggles();
    return `${meshes} mesh${meshes === 1 ? '' : 'es'}, ${Math.round(triangles)} triangles; `
      + `TANGENT on ${withTangents} of ${meshes}; normal map on ${normalMaps} of ${materials.length} materials`;
  }

  function dispose() {
    form.removeEventListener('change', applyToggles);
    controls.dispose();
    scene.traverse((obj) => {
      if (obj.geometry) obj.geometry.dispose();
    });
    for (const m of materials) {
      for (const tex of [m.normalMap, m.map]) if (tex) tex.dispose();
      m.material.dispose();
    }
    checker.dispose();
    renderer.dispose();
    renderer.domElement.remove();
  }

  return { load, dispose, render, canvas: renderer.domElement };
}
