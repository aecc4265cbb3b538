// Maps JSON Pointers (RFC 6901) to positions in the JSON text, so that the
// server's scene errors ({"path": "/objects/3/radii", ...}) can be shown at
// their line. A small tolerant scanner: it records where every value (and
// every member's key) starts and stops at the first syntax error, keeping
// what it found so far.

/** Splits a JSON Pointer into its reference tokens. */
export function parsePointer(pointer) {
  if (pointer === '' || pointer == null) return [];
  return pointer.replace(/^\//, '').split('/').map((t) => t.replace(/~1/g, '/').replace(/~0/g, '~'));
}

function joinPointer(parts) {
  return parts.length === 0 ? '' : '/' + parts.map((p) => String(p).replace(/~/g, '~0').replace(/\//g, '~1')).join('/');
}

/** Map pointer -> {start, keyStart} (character offsets) for every value in text. */
export function indexJson(text) {
  const index = new Map();
  let i = 0;
  const ws = () => {
    while (i < text.length && ' \t\r\n'.includes(text[i])) ++i;
  };
  const fail = () => {
    throw new SyntaxError('stop');
  };
  const string = () => {
    if (text[i] !== '"') fail();
    ++i;
    let out = '';
    while (i < text.length && text[i] !== '"') {
      if (text[i] === '\\') {
        const c = text[i + 1];
        if (c === 'u') {
          out += String.fromCharCode(parseInt(text.slice(i + 2, i + 6), 16));
          i += 6;
        } else {
          out += { n: '\n', t: '\t', r: '\r', b: '\b', f: '\f' }[c] ?? c;
          i += 2;
        }
      } else {
        out += text[i++];
      }
    }
    if (i >= text.length) fail();
    ++i;
    return out;
  };
  const value = (path, keyStart) => {
    ws();
    index.set(joinPointer(path), { start: i, keyStart: keyStart ?? i });
    const c = text[i];
    if (c === '{') {
      ++i;
      ws();
      if (text[i] === '}') { ++i; return; }
      for (;;) {
        ws();
        const ks = i;
        const key = string();
        ws();
        if (text[i] !== ':') fail();
        ++i;
        value([...path, key], ks);
        ws();
        if (text[i] === ',') { ++i; continue; }
        if (text[i] === '}') { ++i; return; }
        fail();
      }
    } else if (c === '[') {
      ++i;
      ws();
      if (text[i] === ']') { ++i; return; }
      for (let n = 0; ; ++n) {
        value([...path, n]);
        ws();
        if (text[i] === ',') { ++i; continue; }
        if (text[i] === ']') { ++i; return; }
        fail();
      }
    } else if (c === '"') {
      string();
    } else {
      const m = /^(-?[0-9.eE+\-]+|true|false|null|NaN|-?Infinity)/.exec(text.slice(i, i + 64));
      if (!m) fail();
      i += m[0].length;
    }
  };
  try {
    value([]);
  } catch {
    // keep the partial index
  }
  return index;
}

/** 1-based line of a character offset. */
export function lineOfOffset(text, offset) {
  let line = 1;
  for (let k = 0; k < offset && k < text.length; ++k) if (text.charCodeAt(k) === 10) ++line;
  return line;
}

/** 1-based line of a UTF-8 byte offset (the server's "invalid JSON at byte N"). */
export function lineOfByte(text, byteOffset) {
  const bytes = new TextEncoder().encode(text);
  let line = 1;
  for (let k = 0; k < byteOffset && k < bytes.length; ++k) if (bytes[k] === 10) ++line;
  return line;
}

/**
 * The line a scene issue {path, message} points at in the JSON text: the
 * value at the pointer, or (for a missing member, "is required") the nearest
 * enclosing value that exists. A syntax error's "at byte N" wins.
 */
export function lineOfPointer(text, pointer, message = '', index = indexJson(text)) {
  const byte = /at byte (\d+)/.exec(message);
  if (byte) return lineOfByte(text, Number(byte[1]));
  const parts = parsePointer(pointer);
  for (let n = parts.length; n >= 0; --n) {
    const hit = index.get(joinPointer(parts.slice(0, n)));
    if (hit) return lineOfOffset(text, n === parts.length ? hit.keyStart : hit.start);
  }
  return 1;
}
