// The live channel to the studio server: one websocket, actions answered by id.
//
// send(action) resolves with the reply carrying the same id (kind "state", "update", "saved",
// "error", "cancelled"...).  Progress messages of a running action go to onProgress.

export class Channel {
  constructor(token) {
    this.token = token;
    this.nextId = 1;
    this.waiting = new Map();
    this.onProgress = () => {};
    this.onClose = () => {};
    this.ready = new Promise((resolve, reject) => {
      const url = `ws://${location.host}/ws?token=${encodeURIComponent(token)}`;
      this.ws = new WebSocket(url);
      this.ws.onopen = () => resolve();
      this.ws.onerror = () => reject(new Error('the studio server refused the connection'));
      this.ws.onclose = (ev) => this.onClose(ev);
      this.ws.onmessage = (ev) => this.receive(JSON.parse(ev.data));
    });
  }

  receive(msg) {
    if (msg.kind === 'progress' || msg.kind === 'cancelling') {
      this.onProgress(msg);
      return;
    }
    const pending = this.waiting.get(msg.id);
    if (pending) {
      this.waiting.delete(msg.id);
      pending(msg);
    }
  }

  get busy() { return this.waiting.size > 0; }

  send(action) {
    const id = this.nextId++;
    return new Promise((resolve) => {
      this.waiting.set(id, resolve);
      this.ws.send(JSON.stringify({ ...action, id }));
    });
  }

  cancel() { this.ws.send(JSON.stringify({ action: 'cancel', id: this.nextId++ })); }

  // HTTP with the token header (uploads).
  async post(path, body, params = {}) {
    const query = new URLSearchParams(params).toString();
    const resp = await fetch(`${path}?${query}`, {
      method: 'POST', body, headers: { 'X-Studio-Token': this.token },
    });
    return resp.json();
  }
}

export function decodeFloats(b64) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new Float32Array(bytes.buffer);
}
