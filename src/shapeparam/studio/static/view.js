// The 3D view: surface, baseline ghost, lattice, parameter markers; picking and dragging.
//
// 2D geometries (airfoils) are drawn in the z = 0 plane under an orthographic camera looking
// down -z (pan and zoom, no rotation); 3D surfaces under a perspective camera with orbit
// controls.  Coordinates on the page are the geometry's own (float32).

import * as THREE from 'three';
import { OrbitControls } from '/static/vendor/OrbitControls.js';

const MARKER = { pilot: 0xe67e00, other: 0x2a7ab0, selected: 0x00b3b3 };

function ramp(t) {  // blue -> cyan -> yellow -> red
  const stops = [[0.19, 0.07, 0.6], [0.1, 0.6, 0.85], [0.95, 0.85, 0.2], [0.85, 0.1, 0.1]];
  const x = Math.min(Math.max(t, 0), 1) * (stops.length - 1);
  const i = Math.min(Math.floor(x), stops.length - 2);
  const f = x - i;
  return stops[i].map((a, k) => a + f * (stops[i + 1][k] - a));
}

export class View {
  constructor(canvas) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.setClearColor(0xffffff, 1);
    this.scene = new THREE.Scene();
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    this.light = new THREE.DirectionalLight(0xffffff, 1.6);
    this.scene.add(this.light);
    this.groups = {};
    for (const name of ['surface', 'ghost', 'lattice', 'markers']) {
      this.groups[name] = new THREE.Group();
      this.scene.add(this.groups[name]);
    }
    this.selection = new Set();
    this.markers = [];  // {mesh, param, vertex}
    this.dim = 3;
    new ResizeObserver(() => this.resize()).observe(canvas.parentElement);
  }

  resize() {
    const w = this.canvas.parentElement.clientWidth, h = this.canvas.parentElement.clientHeight;
    if (!w || !h) return;
    this.renderer.setSize(w, h, false);
    if (this.camera) this.fitAspect(w, h);
    this.render();
  }

  fitAspect(w, h) {
    const cam = this.camera;
    if (cam.isOrthographicCamera) {
      const half = this.extent / 2;
      const aspect = w / h;
      cam.left = -half * aspect; cam.right = half * aspect; cam.top = half; cam.bottom = -half;
    } else {
      cam.aspect = w / h;
    }
    cam.updateProjectionMatrix();
  }

  // (n, dim) float32 -> (n, 3) float32
  to3(points) {
    if (this.dim === 3) return points;
    const n = points.length / 2, out = new Float32Array(3 * n);
    for (let i = 0; i < n; i++) { out[3 * i] = points[2 * i]; out[3 * i + 1] = points[2 * i + 1]; }
    return out;
  }

  setGeometry(state, baseline) {
    this.dim = state.dim;
    this.n = state.n_points;
    this.faces = state.faces;
    this.closed = state.closed;
    for (const g of Object.values(this.groups)) g.clear();
    const base3 = this.to3(baseline);
    const box = new THREE.Box3().setFromBufferAttribute(new THREE.BufferAttribute(base3, 3));
    const size = box.getSize(new THREE.Vector3()), center = box.getCenter(new THREE.Vector3());
    this.center = center;
    this.size = Math.max(size.x, size.y, size.z) || 1;
    if (this.controls) this.controls.dispose();
    const w = this.canvas.parentElement.clientWidth || 800, h = this.canvas.parentElement.clientHeight || 600;
    if (this.dim === 2) {
      this.extent = Math.max(size.y * 3, size.x * 1.2 * h / w) || 1;
      this.camera = new THREE.OrthographicCamera(-1, 1, 1, -1, -10, 10);
      this.camera.position.set(center.x, center.y, 5);
    } else {
      this.camera = new THREE.PerspectiveCamera(35, w / h, this.size / 100, this.size * 100);
      this.camera.position.set(center.x + this.size * 1.2, center.y - this.size * 1.6, center.z + this.size * 1.1);
      this.camera.up.set(0, 0, 1);
    }
    this.fitAspect(w, h);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.target.copy(center);
    if (this.dim === 2) { this.controls.enableRotate = false; this.controls.screenSpacePanning = true; }
    this.controls.mouseButtons = { LEFT: this.dim === 2 ? null : THREE.MOUSE.ROTATE,
      MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.PAN };
    this.controls.addEventListener('change', () => this.render());
    this.controls.update();

    this.surface = this.makeSurface(base3, false);
    this.groups.surface.add(this.surface);
    this.ghost = this.makeSurface(base3, true);
    this.groups.ghost.add(this.ghost);
    this.resize();
  }

  makeSurface(points3, ghost) {
    const geom = new THREE.BufferGeometry();
    geom.setAttribute('position', new THREE.BufferAttribute(points3.slice(), 3));
    const colors = new Float32Array(points3.length).fill(0.55);
    geom.setAttribute('color', new THREE.BufferAttribute(colors, 3));
    if (this.dim === 3 && this.faces) {
      geom.setIndex(this.faces);
      geom.computeVertexNormals();
      if (ghost) {
        return new THREE.Mesh(geom, new THREE.MeshBasicMaterial({ color: 0x888888, wireframe: true,
          transparent: true, opacity: 0.18 }));
      }
      return new THREE.Mesh(geom, new THREE.MeshPhongMaterial({ vertexColors: true,
        side: THREE.DoubleSide, shininess: 20, color: 0xffffff }));
    }
    const Cls = this.closed ? THREE.LineLoop : THREE.Line;
    if (ghost) {
      const line = new Cls(geom, new THREE.LineDashedMaterial({ color: 0x999999, dashSize: this.size / 150,
        gapSize: this.size / 200 }));
      line.computeLineDistances();
      return line;
    }
    const group = new THREE.Group();
    group.add(new Cls(geom, new THREE.LineBasicMaterial({ vertexColors: true })));
    group.add(new THREE.Points(geom, new THREE.PointsMaterial({ vertexColors: true, size: 3, sizeAttenuation: false })));
    group.userData.geometry = geom;
    return group;
  }

  surfaceGeometry() { return this.surface.geometry || this.surface.userData.geometry; }

  setPoints(points) {
    this.points3 = this.to3(points);
    const geom = this.surfaceGeometry();
    geom.attributes.position.array.set(this.points3);
    geom.attributes.position.needsUpdate = true;
    geom.computeBoundingSphere();
    if (this.dim === 3) geom.computeVertexNormals();
  }

  setColour(field, max) {
    const col = this.surfaceGeometry().attributes.color;
    for (let i = 0; i < this.n; i++) {
      const c = field ? ramp(max > 0 ? field[i] / max : 0) : (this.dim === 3 ? [0.62, 0.68, 0.78] : [0.1, 0.1, 0.1]);
      col.array[3 * i] = c[0]; col.array[3 * i + 1] = c[1]; col.array[3 * i + 2] = c[2];
    }
    col.needsUpdate = true;
  }

  setLattice(lattice) {
    this.groups.lattice.clear();
    if (!lattice) return;
    const pts = this.to3(lattice.points);
    const geom = new THREE.BufferGeometry();
    geom.setAttribute('position', new THREE.BufferAttribute(pts, 3));
    this.groups.lattice.add(new THREE.Points(geom, new THREE.PointsMaterial({ color: 0x3355aa, size: 4, sizeAttenuation: false })));
    if (lattice.shape) {
      const shape = lattice.shape, idx = [];
      const strides = shape.map((_, a) => shape.slice(a + 1).reduce((p, q) => p * q, 1));
      const total = shape.reduce((p, q) => p * q, 1);
      for (let c = 0; c < total; c++) {
        for (let a = 0; a < shape.length; a++) {
          const i = Math.floor(c / strides[a]) % shape[a];
          if (i + 1 < shape[a]) idx.push(c, c + strides[a]);
        }
      }
      geom.setIndex(idx);
      this.groups.lattice.add(new THREE.LineSegments(geom, new THREE.LineBasicMaterial({ color: 0x6677bb, transparent: true, opacity: 0.35 })));
    }
  }

  setMarkers(parameters) {
    this.groups.markers.clear();
    this.markers = [];
    const r = this.size / 120;
    const sphere = new THREE.SphereGeometry(r, 12, 8);
    for (const p of parameters) {
      const verts = p.vertices.length > 40 ? [] : p.vertices;
      for (const v of verts) {
        const pilot = p.kind === 'pilot-point';
        const mesh = new THREE.Mesh(sphere, new THREE.MeshBasicMaterial({ color: pilot ? MARKER.pilot : MARKER.other }));
        mesh.position.copy(this.vertex(v));
        mesh.userData = { param: p.name, vertex: v, pilot };
        this.groups.markers.add(mesh);
        this.markers.push(mesh);
      }
    }
    for (const v of this.selection) {
      const mesh = new THREE.Mesh(sphere, new THREE.MeshBasicMaterial({ color: MARKER.selected }));
      mesh.position.copy(this.vertex(v));
      this.groups.markers.add(mesh);
    }
  }

  vertex(i) { return new THREE.Vector3(this.points3[3 * i], this.points3[3 * i + 1], this.points3[3 * i + 2]); }

  toScreen(p) {
    const v = p.clone().project(this.camera);
    const rect = this.canvas.getBoundingClientRect();
    return { x: rect.left + (v.x + 1) / 2 * rect.width, y: rect.top + (1 - v.y) / 2 * rect.height, z: v.z };
  }

  // The vertex nearest to a client position (within `tol` pixels), front-most for 3D surfaces.
  pick(clientX, clientY, tol = 14) {
    if (this.dim === 3) {
      const hit = this.raycastSurface(clientX, clientY);
      if (hit) {
        const f = [hit.face.a, hit.face.b, hit.face.c];
        let best = f[0], bd = Infinity;
        for (const v of f) { const d = this.vertex(v).distanceTo(hit.point); if (d < bd) { bd = d; best = v; } }
        return best;
      }
      return null;
    }
    let best = null, bd = tol * tol;
    for (let i = 0; i < this.n; i++) {
      const s = this.toScreen(this.vertex(i));
      const d = (s.x - clientX) ** 2 + (s.y - clientY) ** 2;
      if (d < bd) { bd = d; best = i; }
    }
    return best;
  }

  ndc(clientX, clientY) {
    const rect = this.canvas.getBoundingClientRect();
    return new THREE.Vector2((clientX - rect.left) / rect.width * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
  }

  raycastSurface(clientX, clientY) {
    const ray = new THREE.Raycaster();
    ray.setFromCamera(this.ndc(clientX, clientY), this.camera);
    const hits = ray.intersectObject(this.surface, false);
    return hits.length ? hits[0] : null;
  }

  markerAt(clientX, clientY, tol = 10) {
    let best = null, bd = tol * tol;
    for (const m of this.markers) {
      const s = this.toScreen(m.position);
      const d = (s.x - clientX) ** 2 + (s.y - clientY) ** 2;
      if (d < bd) { bd = d; best = m; }
    }
    return best;
  }

  // Point on the plane through `origin` facing the camera, under a client position.
  onPlane(clientX, clientY, origin) {
    const ray = new THREE.Raycaster();
    ray.setFromCamera(this.ndc(clientX, clientY), this.camera);
    const normal = this.camera.getWorldDirection(new THREE.Vector3());
    const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(normal, origin);
    const out = new THREE.Vector3();
    return ray.ray.intersectPlane(plane, out) ? out : null;
  }

  // Vertices whose screen position lies in a client rectangle.
  inBox(x0, y0, x1, y1) {
    const out = [];
    const [a, b] = [Math.min(x0, x1), Math.max(x0, x1)], [c, d] = [Math.min(y0, y1), Math.max(y0, y1)];
    for (let i = 0; i < this.n; i++) {
      const s = this.toScreen(this.vertex(i));
      if (s.x >= a && s.x <= b && s.y >= c && s.y <= d && s.z < 1) out.push(i);
    }
    return out;
  }

  worldPerPixel() {
    if (!this.camera.isOrthographicCamera) return null;
    const rect = this.canvas.getBoundingClientRect();
    return (this.camera.right - this.camera.left) / this.camera.zoom / rect.width;
  }

  // Draw at most once per animation frame: target moves may arrive faster than frames
  // (software GL draws slowly), and only the newest state needs drawing.
  render() {
    if (this.frameRequested) return;
    this.frameRequested = true;
    requestAnimationFrame(() => { this.frameRequested = false; this.renderNow(); });
  }

  renderNow() {
    if (!this.camera) return;
    this.light.position.copy(this.camera.position);
    this.renderer.render(this.scene, this.camera);
  }
}
