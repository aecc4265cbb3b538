// Re-tone-mapping on the GPU: the job's linear radiance as a float texture
// (WebGL2, RGB32F, read with texelFetch: no filtering, so no float-linear
// extension is needed) and one fragment shader per exposure step, so a step
// costs one draw call instead of a pass over millions of pixels in script.
// The shader follows core/image.cpp (see tonemap.js); the GPU's pow() and the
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
uniform float scale;   // 2^exposure
uniform int curve;     // 0: ACES fit + gamma 2.2 (whitted), 1: clamp (flat)
uniform int height;
out vec4 colour;
vec3 aces(vec3 x) {
  return clamp(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}
void main() {
  // image rows run top to bottom, gl_FragCoord from the bottom
  ivec2 p = ivec2(int(gl_FragCoord.x), height - 1 - int(gl_FragCoord.y));
  vec3 v = texelFetch(radiance, p, 0).rgb * scale;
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
      scale: gl.getUniformLocation(p, 'scale'),
      curve: gl.getUniformLocation(p, 'curve'),
      height: gl.getUniformLocation(p, 'height'),
    };
    this.vao = gl.createVertexArray();
    this.texture = null;
    this.width = 0;
    this.height = 0;
    this.maxSize = gl.getParameter(gl.MAX_TEXTURE_SIZE);
  }

  /** Whether an image of this size fits in one texture. */
  fits(width, height) {
    return width > 0 && height > 0 && width <= this.maxSize && height <= this.maxSize;
  }

  /** Uploads float RGB (rows top to bottom). */
  load(width, height, data) {
    const gl = this.gl;
    if (this.texture) gl.deleteTexture(this.texture);
    this.texture = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, this.texture);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 4);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGB32F, width, height, 0, gl.RGB, gl.FLOAT, data);
    const err = gl.getError();
    if (err !== gl.NO_ERROR) throw new Error(`the float texture did not load (GL error ${err})`);
    this.width = width;
    this.height = height;
    this.canvas.width = width;
    this.canvas.height = height;
  }

  unload() {
    if (this.texture) this.gl.deleteTexture(this.texture);
    this.texture = null;
    this.width = this.height = 0;
  }

  /** Draws the image at an exposure (stops); curve 'whitted' or 'flat'. */
  draw(exposure, curve) {
    const gl = this.gl;
    if (!this.texture) return;
    gl.viewport(0, 0, this.width, this.height);
    gl.useProgram(this.program);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.texture);
    gl.uniform1i(this.u.radiance, 0);
    gl.uniform1f(this.u.scale, Math.pow(2, exposure));
    gl.uniform1i(this.u.curve, curve === 'flat' ? 1 : 0);
    gl.uniform1i(this.u.height, this.height);
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }
}
