// Re-tone-mapping on the GPU: the job's linear radiance as a float texture
// (WebGL2, RGB32F, read with texelFetch: no filtering, so no float-linear
// extension is needed) and one fragment shader per exposure step, so a step
// costs one draw call instead of a pass over millions of pixels in script.
//
// Until the float data is in (51.8 MB at 2400x1800), the same shader works
// from the 8-bit PNG, uploaded when the image is shown: it undoes the tone
// map (gamma, then the ACES fit solved for x) and applies the exposure. That
// is exact where the PNG is not clipped and a fair approximation where it is
// (255 means "at least the ACES white point"), so the first slider step
// answers at once and the exact frame replaces it when the floats arrive.
// The shader follows core/image/image.cpp (see tonemap.js); the GPU's pow() and the
// conversion to 8 bits may differ from the server by one level in a channel,
// which is why 0 EV shows the server's own PNG and not this canvas.

const VERTEX = `#version 300 es
// one triangle covering the viewport
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}`;

const FRAGMENT = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D radiance;
uniform highp sampler2D png;
uniform int source;    // 0: the float radiance, 1: the tone-mapped PNG, undone
uniform float scale;   // 2^exposure
uniform int curve;     // 0: ACES fit + gamma 2.2 (whitted), 1: clamp (flat)
uniform vec2 outSize;  // the canvas, in pixels
out vec4 colour;
// the texel under this pixel's centre in a texture of its own size;
// image rows run top to bottom, gl_FragCoord from the bottom
ivec2 texel(highp sampler2D t) {
  ivec2 size = textureSize(t, 0);
  ivec2 q = min(ivec2(floor(gl_FragCoord.xy / outSize * vec2(size))), size - 1);
  return ivec2(q.x, size.y - 1 - q.y);
}
vec3 aces(vec3 x) {
  return clamp(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}
// the x >= 0 with aces(x) = a, for a in [0, 1]: (2.51-2.43a)x^2 + (0.03-0.59a)x - 0.14a = 0
vec3 acesInverse(vec3 a) {
  vec3 qa = 2.51 - 2.43 * a, qb = 0.03 - 0.59 * a, qc = -0.14 * a;
  return (-qb + sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa);
}
void main() {
  vec3 v;
  if (source == 0) {
    v = texelFetch(radiance, texel(radiance), 0).rgb;
  } else {
    vec3 y = texelFetch(png, texel(png), 0).rgb;
    v = curve == 0 ? acesInverse(pow(y, vec3(2.2))) : y;
  }
  v *= scale;
  v = curve == 0 ? pow(aces(v), vec3(1.0 / 2.2)) : clamp(v, 0.0, 1.0);
  // NaN shows black, as on the server
  v = vec3(v.r > 0.0 ? v.r : 0.0, v.g > 0.0 ? v.g : 0.0, v.b > 0.0 ? v.b : 0.0);
  colour = vec4(floor(v * 255.0 + 0.5) / 255.0, 1.0);
}`;

function compile(gl, type, source) {
  const s = gl.createShader(type);
  gl.shaderSource(s, source);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s) || 'shader did not compile');
  return s;
}

export class ExposureGl {
  /** Answers null when the browser has no WebGL2 (the caller then tone-maps in a worker). */
  static create(canvas) {
    let gl = null;
    try {
      gl = canvas.getContext('webgl2', { alpha: false, antialias: false, depth: false, preserveDrawingBuffer: true });
    } catch {
      gl = null;
    }
    if (!gl) return null;
    try {
      return new ExposureGl(canvas, gl);
    } catch {
      return null;
    }
  }

  constructor(canvas, gl) {
    this.canvas = canvas;
    this.gl = gl;
    const p = gl.createProgram();
    gl.attachShader(p, compile(gl, gl.VERTEX_SHADER, VERTEX));
    gl.attachShader(p, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p) || 'program did not link');
    this.program = p;
    this.u = {
      radiance: gl.getUniformLocation(p, 'radiance'),
      png: gl.getUniformLocation(p, 'png'),
      source: gl.getUniformLocation(p, 'source'),
      scale: gl.getUniformLocation(p, 'scale'),
      curve: gl.getUniformLocation(p, 'curve'),
      outSize: gl.getUniformLocation(p, 'outSize'),
    };
    this.vao = gl.createVertexArray();
    this.texture = null;
    this.pngTexture = null;
    this.pngKey = null;  // which image the PNG texture holds
    this.width = 0;
    this.height = 0;
    this.maxSize = gl.getParameter(gl.MAX_TEXTURE_SIZE);
  }

  /** Whether an image of this size fits in one texture. */
  fits(width, height) {
    return width > 0 && height > 0 && width <= this.maxSize && height <= this.maxSize;
  }

  texture2d(unit) {
    const gl = this.gl;
    const t = gl.createTexture();
    gl.activeTexture(unit);
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 4);
    return t;
  }

  setSize(width, height) {
    this.width = width;
    this.height = height;
  }

  checkError(what) {
    const err = this.gl.getError();
    if (err !== this.gl.NO_ERROR) throw new Error(`${what} did not load (GL error ${err})`);
  }

  /**
   * Uploads the PNG (an ImageData, or a canvas holding it scaled to the size
   * it is shown at: the stand-in frames need no more) and draws once, unseen,
   * so that the upload and the shader's compilation are done before the
   * slider is touched. width/height: the image's own size.
   */
  loadPng(key, source, width, height) {
    const gl = this.gl;
    if (this.pngTexture) gl.deleteTexture(this.pngTexture);
    this.pngTexture = this.texture2d(gl.TEXTURE1);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    if (source instanceof ImageData) {
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, source.width, source.height, 0, gl.RGBA, gl.UNSIGNED_BYTE,
        new Uint8Array(source.data.buffer, source.data.byteOffset, source.data.byteLength));
    } else {
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, source);
    }
    this.checkError('the PNG texture');
    this.pngKey = key;
    this.setSize(width, height);
    this.draw(0, 'whitted', 'png', [1, 1]);
  }

  /** Uploads float RGB (rows top to bottom). */
  load(width, height, data) {
    const gl = this.gl;
    if (this.texture) gl.deleteTexture(this.texture);
    this.texture = this.texture2d(gl.TEXTURE0);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGB32F, width, height, 0, gl.RGB, gl.FLOAT, data);
    this.checkError('the float texture');
    this.setSize(width, height);
  }

  unload() {
    for (const t of [this.texture, this.pngTexture]) if (t) this.gl.deleteTexture(t);
    this.texture = this.pngTexture = null;
    this.pngKey = null;
  }

  /**
   * Draws the image at an exposure (stops); curve 'whitted' or 'flat'; from
   * 'float' or 'png'; into a canvas of out = [w, h] pixels (the image's size
   * at 1:1, the size it is shown at when fitted: a 2400x1800 image shown 700
   * wide needs a tenth of the shading).
   */
  draw(exposure, curve, from = 'float', out = [this.width, this.height]) {
    const gl = this.gl;
    const tex = from === 'png' ? this.pngTexture : this.texture;
    if (!tex) return;
    const [ow, oh] = out;
    if (this.canvas.width !== ow || this.canvas.height !== oh) {
      this.canvas.width = ow;
      this.canvas.height = oh;
    }
    gl.viewport(0, 0, ow, oh);
    gl.useProgram(this.program);
    // both samplers need a texture of their own unit bound; the unused one may be either
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.texture ?? tex);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, this.pngTexture ?? tex);
    gl.uniform1i(this.u.radiance, 0);
    gl.uniform1i(this.u.png, 1);
    gl.uniform1i(this.u.source, from === 'png' ? 1 : 0);
    gl.uniform1f(this.u.scale, Math.pow(2, exposure));
    gl.uniform1i(this.u.curve, curve === 'flat' ? 1 : 0);
    gl.uniform2f(this.u.outSize, ow, oh);
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }
}
