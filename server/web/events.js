// A server-sent event stream (text/event-stream: a job's or a grading's) read with fetch(), so
// that it carries the bearer token (EventSource cannot send headers). It
// follows the EventSource rules the page relies on: `event:`/`data:`/`id:`/
// `retry:` fields, a blank line ends an event, and after a dropped connection
// it reconnects with Last-Event-ID so the server resumes where it was.
import { apiFetch } from './api.js';

export class JobEvents {
  /** url: the job's links.events; handlers: {type: (data string) => void, error: (err, fatal) => void} */
  constructor(url, handlers) {
    this.url = url;
    this.handlers = handlers;
    this.lastId = null;
    this.retryMs = 2000;
    this.closed = false;
    this.ctrl = null;
    this.failures = 0;  // connections in a row that brought no event
    this.run();
  }

  close() {
    this.closed = true;
    this.ctrl?.abort();
  }

  async run() {
    while (!this.closed) {
      let got = false;
      try {
        this.ctrl = new AbortController();
        const headers = { Accept: 'text/event-stream' };
        if (this.lastId != null) headers['Last-Event-ID'] = this.lastId;
        const res = await apiFetch(this.url, { headers, signal: this.ctrl.signal, cache: 'no-store' });
        if (!res.ok) {
          // 404 (the job is gone), 401 given up, 503 too many streams: EventSource
          // would stop on every non-200 answer too.
          this.fail(new Error(`the event stream answered HTTP ${res.status}`), true);
          return;
        }
        got = await this.read(res.body.getReader());
      } catch (err) {
        if (this.closed) return;
        this.handlers.error?.(err, false);
      }
      if (this.closed) return;
      this.failures = got ? 0 : this.failures + 1;
      if (this.failures >= 5) {
        this.fail(new Error('the event stream keeps failing'), true);
        return;
      }
      await new Promise((r) => setTimeout(r, this.retryMs));
    }
  }

  fail(err, fatal) {
    if (fatal) this.closed = true;
    this.handlers.error?.(err, fatal);
  }

  /** Reads events until the stream ends; answers whether any event came. */
  async read(reader) {
    const decoder = new TextDecoder();
    let buf = '';
    let got = false;
    let type = '', data = [], id = null;
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return got;
      buf += decoder.decode(value, { stream: true });
      let nl;
      while ((nl = buf.search(/\r\n|\r|\n/)) >= 0) {
        const line = buf.slice(0, nl);
        buf = buf.slice(nl + (buf[nl] === '\r' && buf[nl + 1] === '\n' ? 2 : 1));
        if (line === '') {
          if (id != null) this.lastId = id;
          if (data.length) {
            got = true;
            const handler = this.handlers[type || 'message'];
            if (handler) handler(data.join('\n'));
            if (this.closed) {
              reader.cancel().catch(() => {});
              return got;
            }
          }
          type = '';
          data = [];
          id = null;
          continue;
        }
        if (line.startsWith(':')) continue;  // a comment (heartbeat)
        const colon = line.indexOf(':');
        const field = colon < 0 ? line : line.slice(0, colon);
        let v = colon < 0 ? '' : line.slice(colon + 1);
        if (v.startsWith(' ')) v = v.slice(1);
        if (field === 'event') type = v;
        else if (field === 'data') data.push(v);
        else if (field === 'id') id = v;
        else if (field === 'retry' && /^\d+$/.test(v)) this.retryMs = Number(v);
      }
    }
  }
}
