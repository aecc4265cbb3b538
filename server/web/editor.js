// A plain textarea with a line-number gutter and a backdrop that marks lines:
// the server's validation errors and warnings appear in the gutter, as a tint
// of the line and as a note level with the line in a lane right of the text
// area. The lane is a column of its own, so a note never covers the text it
// describes, however long the line (issue 17.9: a note drawn after the text
// and pinned to the right edge hid "48 7" of `DIMENSIONS 64 48 7`). No
// wrapping, so a text line is a screen line.

export class Editor {
  /**
   * @param {{textarea: HTMLTextAreaElement, gutter: HTMLElement, backdrop: HTMLElement, notes: HTMLElement,
   *          onChange?: () => void, onCursor?: (line: number, col: number) => void}} parts
   */
  constructor({ textarea, gutter, backdrop, notes, onChange, onCursor }) {
    this.ta = textarea;
    this.gutter = gutter;
    this.backdrop = backdrop;
    this.notes = notes;
    this.noteList = [];  // {el, line}
    this.editorEl = textarea.closest('.editor');
    this.notes.addEventListener('click', (e) => {
      const line = Number(e.target.closest('.note')?.dataset.line);
      if (line) this.goToLine(line);
    });
    this.onChange = onChange ?? (() => {});
    this.onCursor = onCursor ?? (() => {});
    this.markers = [];   // {line, message, severity: 'error'|'warning'}
    this.stale = false;  // the text changed since the markers were set
    this.lineCount = 0;
    this.ta.addEventListener('input', () => {
      if (this.markers.length) this.stale = true;
      this.render();
      this.onChange();
    });
    this.ta.addEventListener('scroll', () => this.syncScroll());
    new ResizeObserver(() => this.syncScroll()).observe(this.ta);
    for (const ev of ['keyup', 'click', 'select', 'focus']) this.ta.addEventListener(ev, () => this.reportCursor());
    this.ta.addEventListener('keydown', (e) => {
      if (e.key === 'Tab' && !e.ctrlKey && !e.metaKey && !e.altKey && !e.shiftKey) {
        // Tab inserts two spaces (Esc then Tab leaves the editor, as usual for a textarea).
        if (this.escaped) return;
        e.preventDefault();
        this.insert('  ');
      }
      this.escaped = e.key === 'Escape';
    });
    this.render();
  }

  get value() {
    return this.ta.value;
  }

  set value(v) {
    this.ta.value = v;
    this.ta.setSelectionRange(0, 0);
    this.markers = [];
    this.stale = false;
    this.ta.scrollTop = 0;
    this.ta.scrollLeft = 0;
    this.render();
    this.onChange();
  }

  insert(s) {
    const { selectionStart: a, selectionEnd: b } = this.ta;
    this.ta.setRangeText(s, a, b, 'end');
    this.ta.dispatchEvent(new Event('input'));
  }

  /** markers: [{line (1-based), message, severity}] */
  setMarkers(markers) {
    this.markers = markers.filter((m) => Number.isFinite(m.line) && m.line >= 1);
    this.stale = false;
    this.render();
  }

  clearMarkers() {
    this.setMarkers([]);
  }

  reportCursor() {
    const before = this.ta.value.slice(0, this.ta.selectionStart);
    const line = before.split('\n').length;
    const col = this.ta.selectionStart - before.lastIndexOf('\n');
    this.onCursor(line, col);
  }

  /** Puts the caret at the start of a line and scrolls it into view. */
  goToLine(line) {
    const lines = this.ta.value.split('\n');
    const n = Math.max(1, Math.min(line, lines.length));
    let offset = 0;
    for (let k = 0; k < n - 1; ++k) offset += lines[k].length + 1;
    this.ta.focus();
    this.ta.setSelectionRange(offset, offset + lines[n - 1].length);
    const lh = this.lineHeight();
    this.ta.scrollTop = Math.max(0, (n - 3) * lh);
    this.syncScroll();
    this.reportCursor();
  }

  lineHeight() {
    return parseFloat(getComputedStyle(this.ta).lineHeight) || 20;
  }

  syncScroll() {
    const { scrollTop: top, scrollLeft: left } = this.ta;
    this.gutter.scrollTop = top;
    this.backdrop.style.transform = `translate(${-left}px, ${-top}px)`;
    // as wide as the text scrolls, so a marked line stays tinted when scrolled sideways
    this.backdrop.style.width = `${this.ta.scrollWidth}px`;
    if (!this.noteList.length) return;
    const padT = parseFloat(getComputedStyle(this.ta).paddingTop) || 0;
    const lh = this.lineHeight();
    for (const n of this.noteList) n.el.style.top = `${padT + (n.line - 1) * lh - top}px`;
  }

  render() {
    const lines = this.ta.value.split('\n');
    const count = Math.max(lines.length, 1);
    const byLine = new Map();
    for (const m of this.markers) {
      const list = byLine.get(m.line) ?? [];
      list.push(m);
      byLine.set(m.line, list);
    }
    // Markers past the end (e.g. "the scene has no CAMERA_FOV_X" after the last line) go on the last line.
    for (const [line, list] of [...byLine]) {
      if (line > count) {
        byLine.delete(line);
        byLine.set(count, [...(byLine.get(count) ?? []), ...list]);
      }
    }

    const g = document.createDocumentFragment();
    for (let n = 1; n <= count; ++n) {
      const d = document.createElement('div');
      d.className = 'ln';
      d.textContent = String(n);
      d.dataset.line = String(n);
      const ms = byLine.get(n);
      if (ms) {
        d.classList.add(ms.some((m) => m.severity === 'error') ? 'error' : 'warning');
        d.title = ms.map((m) => m.message).join('\n');
      }
      g.appendChild(d);
    }
    // one spare line so the gutter can scroll as far as the textarea (its scrollbar)
    const spare = document.createElement('div');
    spare.className = 'ln spare';
    spare.textContent = ' ';
    g.appendChild(spare);
    this.gutter.replaceChildren(g);

    const b = document.createDocumentFragment();
    const notes = document.createDocumentFragment();
    this.noteList = [];
    if (byLine.size) {
      for (let n = 1; n <= count; ++n) {
        const d = document.createElement('div');
        d.className = 'bl';
        const ms = byLine.get(n);
        if (ms) {
          const sev = ms.some((m) => m.severity === 'error') ? 'error' : 'warning';
          d.classList.add(sev);
          d.dataset.line = String(n);
          const note = document.createElement('div');
          note.className = `note ${sev}`;
          note.dataset.line = String(n);
          note.textContent = ms.map((m) => m.message).join(' · ');
          note.title = ms.map((m) => m.message).join('\n');
          notes.appendChild(note);
          this.noteList.push({ el: note, line: n });
        }
        b.appendChild(d);
      }
    }
    this.notes.replaceChildren(notes);
    this.editorEl?.classList.toggle('has-notes', this.noteList.length > 0);
    this.notes.classList.toggle('stale', this.stale);
    this.backdrop.replaceChildren(b);
    this.lineCount = count;
    this.syncScroll();
  }
}
