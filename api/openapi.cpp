#include "api/openapi.h"

#include <string>
#include <string_view>

#include "core/limits.h"
#include "core/version.h"

namespace rt::api {

using nlohmann::json;

namespace {

// The JSON scene encoding (SCENE.md §1 and §4), exactly as decode_json_scene
// reads it: every key it knows, which are required, their types, ranges and
// defaults. Numbers are read as 32-bit floats, so every number must be finite
// and within float range, and "zero" means zero as a float: |x| <= 2^-150
// rounds to 0, so the zero-length and greater-than-0 checks use that bound.
// The server's configurable size and count limits (over them is 413, not
// 400) are described, not enforced here.
constexpr std::string_view kSceneSchema = R"json(
{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "$id": "/v1/scene.schema.json",
  "title": "Scene",
  "description": "A scene in the JSON encoding (SCENE.md §4). Keys not listed here are errors, as are wrong types, numbers outside the range of a 32-bit float, zero-length direction vectors and sizes that are not greater than 0. The same scene in the course text format decodes to the same model and renders to the same bytes.",
  "type": "object",
  "required": ["width", "height", "camera"],
  "additionalProperties": false,
  "properties": {
    "$schema": {
      "title": "$schema",
      "description": "Ignored by the renderer: lets a scene file name its schema. Any value.",
      "examples": ["/v1/scene.schema.json"]
    },
    "width": {
      "title": "width",
      "description": "Image width. Type: integer. Unit: pixels. Required, at least 1.",
      "$ref": "#/$defs/number",
      "type": "integer",
      "minimum": 1,
      "examples": [640]
    },
    "height": {
      "title": "height",
      "description": "Image height. Type: integer. Unit: pixels. Required, at least 1.",
      "$ref": "#/$defs/number",
      "type": "integer",
      "minimum": 1,
      "examples": [480]
    },
    "background": {
      "title": "background",
      "description": "Colour of rays that hit nothing (and, by default, of rays past the ray-depth limit). Type: rgb. Unit: linear RGB. Default: [0, 0, 0].",
      "$ref": "#/$defs/rgb",
      "default": [0, 0, 0]
    },
    "integrator": {
      "title": "integrator",
      "description": "How a pixel is computed. \"whitted\": lighting, shadows, reflection and refraction, then ACES tone mapping and gamma 1/2.2 (lecture 2). \"flat\": the colour of the object hit, no lighting, no tone mapping, no gamma (lecture 1). \"path\": Monte Carlo path tracing (SCENE.md §8, lectures 3 and 4): objects emit (emission), rays that escape see the background, lights and ambient play no part, diffuse bounces mix cosine-weighted and light sampling; samples rays a pixel averaged before ACES and gamma. Type: string. Default: \"whitted\".",
      "type": "string",
      "enum": ["whitted", "flat", "path"],
      "default": "whitted"
    },
    "ray_depth": {
      "title": "ray_depth",
      "description": "At most this many rays on a path: the camera ray plus ray_depth - 1 reflections or refractions. A ray past the limit returns the background colour (black with ?depth_limit_color=black). Type: integer. Unit: rays. Default: 8.",
      "$ref": "#/$defs/number",
      "type": "integer",
      "minimum": 1,
      "default": 8
    },
    "samples": {
      "title": "samples",
      "description": "Rays per pixel, their linear radiance averaged before tone mapping (SCENE.md §7). 1 is the ray through the pixel centre; more are spread over the pixel by a deterministic sequence keyed by the pixel, the sample and the job's seed. Type: integer. Unit: rays per pixel. Default: 1.",
      "$ref": "#/$defs/number",
      "type": "integer",
      "minimum": 1,
      "default": 1
    },
    "ambient": {
      "title": "ambient",
      "description": "Ambient light intensity added to every diffuse surface. Type: rgb. Unit: linear RGB amount of light. Default: [0, 0, 0].",
      "$ref": "#/$defs/rgb",
      "default": [0, 0, 0]
    },
    "camera": {"$ref": "#/$defs/camera"},
    "lights": {
      "title": "lights",
      "description": "The lights. Type: array of light. Default: [] (no lights).",
      "type": "array",
      "items": {"$ref": "#/$defs/light"},
      "default": []
    },
    "objects": {
      "title": "objects",
      "description": "The primitives. Type: array of object. Default: [] (nothing to hit).",
      "type": "array",
      "items": {"$ref": "#/$defs/object"},
      "default": []
    }
  },
  "$defs": {
    "number": {
      "title": "number",
      "description": "A finite number within the range of a 32-bit float (|x| <= 3.4028234663852886e38); the renderer stores it as a 32-bit float.",
      "type": "number",
      "minimum": -3.4028234663852886e38,
      "maximum": 3.4028234663852886e38
    },
    "vec3": {
      "title": "vec3",
      "description": "Three numbers [x, y, z].",
      "type": "array",
      "items": {"$ref": "#/$defs/number"},
      "minItems": 3,
      "maxItems": 3
    },
    "rgb": {
      "title": "rgb",
      "description": "Three numbers [r, g, b], linear, not clamped.",
      "$ref": "#/$defs/vec3"
    },
    "float_zero": {
      "title": "float zero",
      "description": "A number that is 0 as a 32-bit float: |x| <= 2^-150 = 7.006492321624085e-46 (anything smaller in magnitude rounds to 0).",
      "minimum": -7.006492321624085e-46,
      "maximum": 7.006492321624085e-46
    },
    "direction": {
      "title": "direction",
      "description": "A vector [x, y, z] of any length but 0 (as 32-bit floats: not every component float zero); used as given or normalised where SCENE.md says so.",
      "$ref": "#/$defs/vec3",
      "not": {"items": {"$ref": "#/$defs/float_zero"}}
    },
    "size": {
      "title": "size",
      "description": "Three sizes [x, y, z], each greater than 0 as a 32-bit float (above 2^-150 = 7.006492321624085e-46). Unit: world units.",
      "$ref": "#/$defs/vec3",
      "items": {"exclusiveMinimum": 7.006492321624085e-46}
    },
    "rotation": {
      "title": "rotation",
      "description": "A quaternion [x, y, z, w] (w last) rotating object space into world space; any length but 0 (as 32-bit floats: not every component float zero; normalised by the renderer).",
      "type": "array",
      "items": {"$ref": "#/$defs/number"},
      "minItems": 4,
      "maxItems": 4,
      "not": {"items": {"$ref": "#/$defs/float_zero"}}
    },
    "camera": {
      "title": "camera",
      "description": "The pinhole camera. Required. The ray through pixel (px, py) is normalize(X·right + Y·up + forward) with X = (2(px+0.5)/width - 1)·tan(fov_x/2) and Y = -(2(py+0.5)/height - 1)·tan(fov_x/2)·height/width; right, up and forward are used as given, not normalised.",
      "type": "object",
      "required": ["position", "right", "up", "forward", "fov_x"],
      "additionalProperties": false,
      "properties": {
        "position": {
          "title": "position",
          "description": "Eye position. Type: vec3. Unit: world units. Required.",
          "$ref": "#/$defs/vec3"
        },
        "right": {
          "title": "right",
          "description": "Image x axis in world space. Type: direction. Required.",
          "$ref": "#/$defs/direction"
        },
        "up": {
          "title": "up",
          "description": "Image y axis (up) in world space. Type: direction. Required.",
          "$ref": "#/$defs/direction"
        },
        "forward": {
          "title": "forward",
          "description": "Viewing direction. Type: direction. Required.",
          "$ref": "#/$defs/direction"
        },
        "fov_x": {
          "title": "fov_x",
          "description": "Horizontal field of view. Type: number. Unit: radians. Required, 0 < fov_x < pi as the single-precision float the renderer stores (so at most 3.1415925 and at least 1e-45 here; values in between those and the exact bounds round onto 0 or past pi).",
          "$ref": "#/$defs/number",
          "minimum": 1e-45,
          "maximum": 3.1415925,
          "examples": [1.5708]
        }
      }
    },
    "light": {
      "title": "light",
      "description": "A directional or a point light, told apart by \"type\".",
      "oneOf": [{"$ref": "#/$defs/directional_light"}, {"$ref": "#/$defs/point_light"}]
    },
    "directional_light": {
      "title": "directional light",
      "description": "Light from infinitely far away, from one direction.",
      "type": "object",
      "required": ["type", "direction", "intensity"],
      "additionalProperties": false,
      "properties": {
        "type": {"title": "type", "const": "directional"},
        "direction": {
          "title": "direction",
          "description": "Direction towards the light (normalised on load). Type: direction. Required.",
          "$ref": "#/$defs/direction"
        },
        "intensity": {
          "title": "intensity",
          "description": "Intensity. Type: rgb. Unit: linear RGB amount of light, unbounded. Required.",
          "$ref": "#/$defs/rgb"
        }
      }
    },
    "point_light": {
      "title": "point light",
      "description": "Light from one point, attenuated with distance.",
      "type": "object",
      "required": ["type", "position", "intensity"],
      "additionalProperties": false,
      "properties": {
        "type": {"title": "type", "const": "point"},
        "position": {
          "title": "position",
          "description": "Light position. Type: vec3. Unit: world units. Required.",
          "$ref": "#/$defs/vec3"
        },
        "intensity": {
          "title": "intensity",
          "description": "Intensity before attenuation. Type: rgb. Unit: linear RGB amount of light, unbounded. Required.",
          "$ref": "#/$defs/rgb"
        },
        "attenuation": {
          "title": "attenuation",
          "description": "[c0, c1, c2]: the intensity at distance R (world units) is divided by c0 + c1·R + c2·R². Each at least 0, not all 0 (as 32-bit floats: no component below -2^-150, not every component float zero). Type: vec3. Default: [1, 0, 0] (no attenuation).",
          "$ref": "#/$defs/vec3",
          "items": {"minimum": -7.006492321624085e-46},
          "not": {"items": {"$ref": "#/$defs/float_zero"}},
          "default": [1, 0, 0]
        }
      }
    },
    "object": {
      "title": "object",
      "description": "A plane, an ellipsoid or a box, told apart by \"type\".",
      "oneOf": [{"$ref": "#/$defs/plane"}, {"$ref": "#/$defs/ellipsoid"}, {"$ref": "#/$defs/box"}]
    },
    "position": {
      "title": "position",
      "description": "Where the object's origin is. Type: vec3. Unit: world units. Default: [0, 0, 0].",
      "$ref": "#/$defs/vec3",
      "default": [0, 0, 0]
    },
    "object_rotation": {
      "title": "rotation",
      "description": "Rotation of object space into world space: world = position + Q·local·conj(Q). Type: rotation, [x, y, z, w]. Default: [0, 0, 0, 1] (none).",
      "$ref": "#/$defs/rotation",
      "default": [0, 0, 0, 1]
    },
    "color": {
      "title": "color",
      "description": "Surface colour. Type: rgb. Default: [1, 1, 1].",
      "$ref": "#/$defs/rgb",
      "default": [1, 1, 1]
    },
    "emission": {
      "title": "emission",
      "description": "Light the surface emits, the same in every direction (Le = emission), seen by the path integrator only; an emitting box or ellipsoid is also sampled as a light. Type: rgb. Unit: linear RGB radiance. Default: [0, 0, 0].",
      "$ref": "#/$defs/rgb",
      "default": [0, 0, 0]
    },
    "material": {
      "title": "material",
      "description": "\"diffuse\": lit by the lights and the ambient light; \"metallic\": colour times the reflected ray; \"dielectric\": Schlick-weighted reflection and refraction (glass, see ior). Type: string. Default: \"diffuse\".",
      "type": "string",
      "enum": ["diffuse", "metallic", "dielectric"],
      "default": "diffuse"
    },
    "ior": {
      "title": "ior",
      "description": "Index of refraction of a dielectric (the outside is 1). Type: number, greater than 0. Unit: none (ratio). Default: 1.5.",
      "$ref": "#/$defs/number",
      "exclusiveMinimum": 0,
      "default": 1.5
    },
    "plane": {
      "title": "plane",
      "description": "The plane through position with the given normal; its inside is the half space behind the normal.",
      "type": "object",
      "required": ["type", "normal"],
      "additionalProperties": false,
      "properties": {
        "type": {"title": "type", "const": "plane"},
        "normal": {
          "title": "normal",
          "description": "Plane normal in object space. Type: direction. Required.",
          "$ref": "#/$defs/direction"
        },
        "position": {"$ref": "#/$defs/position"},
        "rotation": {"$ref": "#/$defs/object_rotation"},
        "color": {"$ref": "#/$defs/color"},
        "emission": {"$ref": "#/$defs/emission"},
        "material": {"$ref": "#/$defs/material"},
        "ior": {"$ref": "#/$defs/ior"}
      }
    },
    "ellipsoid": {
      "title": "ellipsoid",
      "description": "The ellipsoid (x/rx)² + (y/ry)² + (z/rz)² <= 1 in object space.",
      "type": "object",
      "required": ["type", "radii"],
      "additionalProperties": false,
      "properties": {
        "type": {"title": "type", "const": "ellipsoid"},
        "radii": {
          "title": "radii",
          "description": "Radii [rx, ry, rz], each greater than 0. Type: size. Unit: world units. Required.",
          "$ref": "#/$defs/size"
        },
        "position": {"$ref": "#/$defs/position"},
        "rotation": {"$ref": "#/$defs/object_rotation"},
        "color": {"$ref": "#/$defs/color"},
        "emission": {"$ref": "#/$defs/emission"},
        "material": {"$ref": "#/$defs/material"},
        "ior": {"$ref": "#/$defs/ior"}
      }
    },
    "box": {
      "title": "box",
      "description": "The box |x| <= sx, |y| <= sy, |z| <= sz in object space.",
      "type": "object",
      "required": ["type", "half_size"],
      "additionalProperties": false,
      "properties": {
        "type": {"title": "type", "const": "box"},
        "half_size": {
          "title": "half_size",
          "description": "Half sizes [sx, sy, sz], each greater than 0. Type: size. Unit: world units. Required.",
          "$ref": "#/$defs/size"
        },
        "position": {"$ref": "#/$defs/position"},
        "rotation": {"$ref": "#/$defs/object_rotation"},
        "color": {"$ref": "#/$defs/color"},
        "emission": {"$ref": "#/$defs/emission"},
        "material": {"$ref": "#/$defs/material"},
        "ior": {"$ref": "#/$defs/ior"}
      }
    }
  },
  "examples": [
    {
      "width": 640, "height": 480,
      "background": [0, 0, 0.5],
      "integrator": "whitted",
      "ray_depth": 8,
      "ambient": [0.025, 0.025, 0.025],
      "camera": {"position": [0, 1.5, 0], "right": [1, 0, 0], "up": [0, 1, 0],
                 "forward": [0, 0, -1], "fov_x": 1.5708},
      "lights": [
        {"type": "directional", "direction": [0.53, 0.80, 0.27], "intensity": [1, 1, 1]},
        {"type": "point", "position": [-1, 0.5, -2], "intensity": [0.1, 2, 0.1], "attenuation": [1, 0, 0.1]}
      ],
      "objects": [
        {"type": "ellipsoid", "radii": [2, 2, 2], "position": [-1, 1, -5], "color": [1, 0, 0]},
        {"type": "plane", "normal": [0, 1, 0], "color": [0, 1, 0], "material": "metallic"},
        {"type": "box", "half_size": [0.5, 0.5, 0.5], "position": [1.5, 2.5, -3],
         "rotation": [0.31246, 0.15623, 0.15623, 0.92388], "color": [1, 1, 0],
         "material": "dielectric", "ior": 1.5}
      ]
    }
  ]
}
)json";

// The HTTP contract of API.md. components/schemas/Scene is filled in from
// kSceneSchema; everything else is here.
constexpr std::string_view kOpenApi = R"json(
{
  "openapi": "3.1.0",
  "info": {
    "title": "Whitted ray-tracing render service",
    "version": "1.0.0",
    "summary": "Renders course scenes (text or JSON) with a Whitted ray tracer, as jobs or synchronously.",
    "description": "Submit a scene as JSON (application/json, components/schemas/Scene, also served at /v1/scene.schema.json) or in the course's line-based text format (text/plain), then poll the job, follow its server-sent events, fetch the image as PNG, PPM, PFM or raw float32, and compare it with a reference image. Every 4xx and 5xx answer is an RFC 9457 problem (application/problem+json). With an API token configured, every /v1/ request needs `Authorization: Bearer <token>`; /healthz, /readyz, /metrics and / stay open. Every GET also answers HEAD. A method a path does not allow answers 405 with an Allow header; OPTIONS on a path answers 204 with Allow."
  },
  "tags": [
    {"name": "jobs", "description": "Queue a render, follow it, cancel it."},
    {"name": "images", "description": "The finished images of a job."},
    {"name": "compare", "description": "Compare a job's image with a reference image."},
    {"name": "render", "description": "Render synchronously."},
    {"name": "examples", "description": "Example scenes shipped with the server."},
    {"name": "meta", "description": "This document and the scene schema."},
    {"name": "operations", "description": "Health, readiness, metrics, the browser frontend."}
  ],
  "security": [{"bearer": []}],
  "paths": {
    "/": {
      "get": {
        "tags": ["operations"],
        "operationId": "getFrontend",
        "summary": "The browser frontend",
        "security": [],
        "responses": {
          "200": {
            "description": "The single-page frontend.",
            "content": {"text/html": {"schema": {"type": "string"}}}
          },
          "404": {
            "description": "The server runs without a frontend (no web directory configured).",
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
          },
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/healthz": {
      "get": {
        "tags": ["operations"],
        "operationId": "getHealth",
        "summary": "Liveness",
        "security": [],
        "responses": {
          "200": {
            "description": "The process is up.",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Health"}}}
          },
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/readyz": {
      "get": {
        "tags": ["operations"],
        "operationId": "getReady",
        "summary": "Readiness: whether new jobs are accepted",
        "security": [],
        "responses": {
          "200": {
            "description": "Accepting jobs.",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Ready"}}}
          },
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "503": {
            "description": "Not accepting jobs: draining for shutdown, or the queue is full (then with Retry-After).",
            "headers": {"Retry-After": {"$ref": "#/components/headers/RetryAfterOptional"}},
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
          }
        }
      }
    },
    "/metrics": {
      "get": {
        "tags": ["operations"],
        "operationId": "getMetrics",
        "summary": "Prometheus metrics",
        "description": "Prometheus text exposition format 0.0.4: jobs by state, queue depth, render seconds histogram, rays traced, HTTP requests by route and code.",
        "security": [],
        "responses": {
          "200": {
            "description": "The metrics.",
            "content": {"text/plain; version=0.0.4": {"schema": {"type": "string"}}}
          },
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/v1/openapi.json": {
      "get": {
        "tags": ["meta"],
        "operationId": "getOpenApi",
        "summary": "This OpenAPI document",
        "responses": {
          "200": {
            "description": "The OpenAPI 3.1 document of the service.",
            "content": {"application/json": {"schema": {"type": "object", "required": ["openapi", "info", "paths"]}}}
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/v1/scene.schema.json": {
      "get": {
        "tags": ["meta"],
        "operationId": "getSceneSchema",
        "summary": "The JSON Schema of the JSON scene",
        "responses": {
          "200": {
            "description": "A JSON Schema (draft 2020-12) document, $id /v1/scene.schema.json: components/schemas/Scene as a standalone schema.",
            "content": {"application/schema+json": {"schema": {"type": "object", "required": ["$schema", "$id"]}}}
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/v1/examples": {
      "get": {
        "tags": ["examples"],
        "operationId": "listExamples",
        "summary": "The example scenes",
        "responses": {
          "200": {
            "description": "Every example scene, with its encoding and where to fetch it.",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ExampleList"}}}
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/v1/examples/{name}": {
      "parameters": [{"$ref": "#/components/parameters/ExampleName"}],
      "get": {
        "tags": ["examples"],
        "operationId": "getExample",
        "summary": "One example scene file",
        "responses": {
          "200": {
            "description": "The scene file, as it can be posted to /v1/jobs: text/plain for the course format, application/json for a JSON scene.",
            "content": {
              "text/plain": {"schema": {"type": "string"}},
              "application/json": {"schema": {"$ref": "#/components/schemas/Scene"}}
            }
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/v1/jobs": {
      "post": {
        "tags": ["jobs"],
        "operationId": "createJob",
        "summary": "Validate a scene and queue its render",
        "description": "The scene is decoded and checked before anything is queued. A scene identical to one being rendered (same scene, options and renderer version: the job's key) joins that render (shared: true).",
        "parameters": [
          {"$ref": "#/components/parameters/Strict"},
          {"$ref": "#/components/parameters/DepthLimitColor"}
        ],
        "requestBody": {"$ref": "#/components/requestBodies/Scene"},
        "responses": {
          "202": {
            "description": "Queued (or joined a render in progress). Lenient-reading warnings are in the status's warnings.",
            "headers": {"Location": {"$ref": "#/components/headers/JobLocation"}},
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/JobStatus"}}}
          },
          "400": {"$ref": "#/components/responses/InvalidScene"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "413": {"$ref": "#/components/responses/SceneTooLarge"},
          "415": {"$ref": "#/components/responses/UnsupportedMediaType"},
          "429": {"$ref": "#/components/responses/QueueFull"},
          "503": {"$ref": "#/components/responses/Draining"}
        }
      },
      "get": {
        "tags": ["jobs"],
        "operationId": "listJobs",
        "summary": "Recent jobs, newest first",
        "parameters": [
          {"$ref": "#/components/parameters/Limit"},
          {"$ref": "#/components/parameters/StateFilter"}
        ],
        "responses": {
          "200": {
            "description": "At most `limit` jobs, newest first.",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/JobList"}}}
          },
          "400": {"$ref": "#/components/responses/BadRequest"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"}
        }
      }
    },
    "/v1/jobs/{id}": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "get": {
        "tags": ["jobs"],
        "operationId": "getJob",
        "summary": "A job's status",
        "responses": {
          "200": {
            "description": "The job's status.",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/JobStatus"}}}
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "410": {"$ref": "#/components/responses/Gone"}
        }
      },
      "delete": {
        "tags": ["jobs"],
        "operationId": "deleteJob",
        "summary": "Cancel a job, or delete a finished job's result",
        "description": "A queued or running job is cancelled (state cancelled); a finished job's images are deleted, after which its image routes answer 410.",
        "responses": {
          "200": {
            "description": "The job's status after the cancellation or deletion.",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/JobStatus"}}}
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "410": {"$ref": "#/components/responses/Gone"}
        }
      }
    },
    "/v1/jobs/{id}/image.png": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "get": {
        "tags": ["images"],
        "operationId": "getJobPng",
        "summary": "The image as PNG",
        "description": "Tone-mapped (ACES), gamma-corrected (1/2.2) 8-bit RGB; for the flat integrator, the colours as they are.",
        "parameters": [{"$ref": "#/components/parameters/IfNoneMatch"}],
        "responses": {
          "200": {
            "description": "The PNG.",
            "headers": {
              "ETag": {"$ref": "#/components/headers/ETag"},
              "X-Image-Width": {"$ref": "#/components/headers/XImageWidth"},
              "X-Image-Height": {"$ref": "#/components/headers/XImageHeight"},
              "X-Image-Channels": {"$ref": "#/components/headers/XImageChannels"}
            },
            "content": {"image/png": {"schema": {"type": "string", "contentMediaType": "image/png"}}}
          },
          "304": {"$ref": "#/components/responses/NotModified"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "409": {"$ref": "#/components/responses/NotReady"},
          "410": {"$ref": "#/components/responses/Gone"}
        }
      }
    },
    "/v1/jobs/{id}/image.ppm": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "get": {
        "tags": ["images"],
        "operationId": "getJobPpm",
        "summary": "The image as binary PPM (P6)",
        "description": "The same 8-bit pixels as the PNG.",
        "parameters": [{"$ref": "#/components/parameters/IfNoneMatch"}],
        "responses": {
          "200": {
            "description": "The PPM.",
            "headers": {
              "ETag": {"$ref": "#/components/headers/ETag"},
              "X-Image-Width": {"$ref": "#/components/headers/XImageWidth"},
              "X-Image-Height": {"$ref": "#/components/headers/XImageHeight"},
              "X-Image-Channels": {"$ref": "#/components/headers/XImageChannels"}
            },
            "content": {"image/x-portable-pixmap": {"schema": {"type": "string", "contentMediaType": "image/x-portable-pixmap"}}}
          },
          "304": {"$ref": "#/components/responses/NotModified"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "409": {"$ref": "#/components/responses/NotReady"},
          "410": {"$ref": "#/components/responses/Gone"}
        }
      }
    },
    "/v1/jobs/{id}/image.pfm": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "get": {
        "tags": ["images"],
        "operationId": "getJobPfm",
        "summary": "The linear HDR radiance as PFM",
        "description": "Linear radiance before tone mapping, RGB float32 PFM (\"PF\"), rows bottom to top as PFM requires.",
        "parameters": [{"$ref": "#/components/parameters/IfNoneMatch"}],
        "responses": {
          "200": {
            "description": "The PFM.",
            "headers": {
              "ETag": {"$ref": "#/components/headers/ETag"},
              "X-Image-Width": {"$ref": "#/components/headers/XImageWidth"},
              "X-Image-Height": {"$ref": "#/components/headers/XImageHeight"},
              "X-Image-Channels": {"$ref": "#/components/headers/XImageChannels"}
            },
            "content": {"image/x-portable-floatmap": {"schema": {"type": "string", "contentMediaType": "image/x-portable-floatmap"}}}
          },
          "304": {"$ref": "#/components/responses/NotModified"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "409": {"$ref": "#/components/responses/NotReady"},
          "410": {"$ref": "#/components/responses/Gone"}
        }
      }
    },
    "/v1/jobs/{id}/image.f32": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "get": {
        "tags": ["images"],
        "operationId": "getJobF32",
        "summary": "The linear HDR radiance as raw float32",
        "description": "The same linear radiance as the PFM, as raw little-endian float32 RGB, rows top to bottom, no header: width × height × 3 × 4 bytes; the size is in the X-Image-* headers (which every image route sends).",
        "parameters": [{"$ref": "#/components/parameters/IfNoneMatch"}],
        "responses": {
          "200": {
            "description": "The raw float32 pixels.",
            "headers": {
              "ETag": {"$ref": "#/components/headers/ETag"},
              "X-Image-Width": {"$ref": "#/components/headers/XImageWidth"},
              "X-Image-Height": {"$ref": "#/components/headers/XImageHeight"},
              "X-Image-Channels": {"$ref": "#/components/headers/XImageChannels"}
            },
            "content": {"application/octet-stream": {"schema": {"type": "string", "contentMediaType": "application/octet-stream"}}}
          },
          "304": {"$ref": "#/components/responses/NotModified"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "409": {"$ref": "#/components/responses/NotReady"},
          "410": {"$ref": "#/components/responses/Gone"}
        }
      }
    },
    "/v1/jobs/{id}/events": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "get": {
        "tags": ["jobs"],
        "operationId": "getJobEvents",
        "summary": "Server-sent events of a job",
        "description": "A text/event-stream. Events: `state` (data: the JobStatus; the first event, and on every state change), `progress` (data: {\"progress\": 0.42, \"state\": \"running\"}), `done` (data: the final JobStatus, or {\"id\", \"state\": \"gone\"} when the job was dropped meanwhile; the stream then ends). Each event has an `id:` line, the job's version: a client that reconnects with Last-Event-ID gets only what changed after that version. The stream opens with `retry: 2000`; comment lines (`: heartbeat`) keep idle connections open.",
        "parameters": [{"$ref": "#/components/parameters/LastEventId"}],
        "responses": {
          "200": {
            "description": "The event stream.",
            "content": {
              "text/event-stream": {
                "schema": {"type": "string"},
                "x-events": {
                  "state": {"$ref": "#/components/schemas/JobStatus"},
                  "progress": {"$ref": "#/components/schemas/ProgressEvent"},
                  "done": {"oneOf": [{"$ref": "#/components/schemas/JobStatus"}, {"$ref": "#/components/schemas/GoneEvent"}]}
                }
              }
            }
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "410": {"$ref": "#/components/responses/Gone"},
          "503": {
            "description": "Too many event streams are open (the configured cap, 8 by default); try again after Retry-After seconds.",
            "headers": {"Retry-After": {"$ref": "#/components/headers/RetryAfter"}},
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
          }
        }
      }
    },
    "/v1/jobs/{id}/compare": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "post": {
        "tags": ["compare"],
        "operationId": "compareJob",
        "summary": "Compare the job's 8-bit image with a reference image",
        "description": "Per-channel comparison of the job's 8-bit image (the PNG's pixels) with the reference in the body, as the grading service judges renders. The diff image is kept for GET diff.png.",
        "parameters": [{"$ref": "#/components/parameters/Threshold"}],
        "requestBody": {
          "required": true,
          "description": "The reference image, the same size as the job's image.",
          "content": {
            "image/png": {"schema": {"type": "string", "contentMediaType": "image/png"}},
            "image/x-portable-pixmap": {"schema": {"type": "string", "contentMediaType": "image/x-portable-pixmap"}},
            "application/octet-stream": {"schema": {"type": "string", "description": "PNG or PPM, told apart by its signature."}}
          }
        },
        "responses": {
          "200": {
            "description": "The comparison.",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CompareResult"}}}
          },
          "400": {
            "description": "The body is not a decodable PNG or PPM, or threshold is malformed.",
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "409": {"$ref": "#/components/responses/NotReady"},
          "410": {"$ref": "#/components/responses/Gone"},
          "413": {
            "description": "The body is over the size limit, or the reference image over the pixel limit.",
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
          },
          "415": {
            "description": "Content-Type is not image/png, image/x-portable-pixmap or application/octet-stream.",
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
          },
          "422": {
            "description": "The reference image's size differs from the job's; the detail and reference_size / render_size name both sizes.",
            "content": {
              "application/problem+json": {
                "schema": {
                  "allOf": [
                    {"$ref": "#/components/schemas/Problem"},
                    {
                      "type": "object",
                      "required": ["reference_size", "render_size"],
                      "properties": {
                        "reference_size": {"$ref": "#/components/schemas/Size"},
                        "render_size": {"$ref": "#/components/schemas/Size"}
                      }
                    }
                  ]
                }
              }
            }
          }
        }
      }
    },
    "/v1/jobs/{id}/diff.png": {
      "parameters": [{"$ref": "#/components/parameters/JobId"}],
      "get": {
        "tags": ["compare"],
        "operationId": "getJobDiff",
        "summary": "Where the last comparison differed",
        "description": "Black where the images are equal, dark blue where a pixel differs within the threshold, red (scaled by the difference) where it differs by more.",
        "responses": {
          "200": {
            "description": "The diff image of the job's last comparison.",
            "content": {"image/png": {"schema": {"type": "string", "contentMediaType": "image/png"}}}
          },
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {
            "description": "Unknown job, or the job has not been compared yet.",
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
          },
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "410": {"$ref": "#/components/responses/Gone"}
        }
      }
    },
    "/v1/render": {
      "post": {
        "tags": ["render"],
        "operationId": "renderScene",
        "summary": "Render a scene synchronously and answer with the image",
        "description": "Queues a job like POST /v1/jobs and waits for it up to timeout_ms. The job id is in X-Job-Id; the job stays queryable under /v1/jobs/{id}.",
        "parameters": [
          {"$ref": "#/components/parameters/Strict"},
          {"$ref": "#/components/parameters/DepthLimitColor"},
          {"$ref": "#/components/parameters/Format"},
          {"$ref": "#/components/parameters/TimeoutMs"},
          {"$ref": "#/components/parameters/IfNoneMatch"}
        ],
        "requestBody": {"$ref": "#/components/requestBodies/Scene"},
        "responses": {
          "200": {
            "description": "The image in the asked format: the same bytes and headers as the job's image routes, plus X-Job-Id and Location.",
            "headers": {
              "X-Job-Id": {"$ref": "#/components/headers/XJobId"},
              "Location": {"$ref": "#/components/headers/JobLocation"},
              "ETag": {"$ref": "#/components/headers/ETag"},
              "X-Image-Width": {"$ref": "#/components/headers/XImageWidth"},
              "X-Image-Height": {"$ref": "#/components/headers/XImageHeight"},
              "X-Image-Channels": {"$ref": "#/components/headers/XImageChannels"}
            },
            "content": {
              "image/png": {"schema": {"type": "string", "contentMediaType": "image/png"}},
              "image/x-portable-pixmap": {"schema": {"type": "string", "contentMediaType": "image/x-portable-pixmap"}},
              "image/x-portable-floatmap": {"schema": {"type": "string", "contentMediaType": "image/x-portable-floatmap"}},
              "application/octet-stream": {"schema": {"type": "string", "contentMediaType": "application/octet-stream"}}
            }
          },
          "304": {"$ref": "#/components/responses/NotModified"},
          "400": {"$ref": "#/components/responses/InvalidScene"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "405": {"$ref": "#/components/responses/MethodNotAllowed"},
          "413": {"$ref": "#/components/responses/SceneTooLarge"},
          "415": {"$ref": "#/components/responses/UnsupportedMediaType"},
          "429": {"$ref": "#/components/responses/QueueFull"},
          "500": {
            "description": "The render failed; job is the failed job's status.",
            "headers": {
              "X-Job-Id": {"$ref": "#/components/headers/XJobId"},
              "Location": {"$ref": "#/components/headers/JobLocation"}
            },
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/JobProblem"}}}
          },
          "503": {
            "description": "The render did not finish within timeout_ms (or was cancelled): the job goes on, poll Location; job is its status then. Or the server is shutting down and accepts no jobs (no job, no Location).",
            "headers": {
              "Location": {"$ref": "#/components/headers/JobLocationOptional"},
              "X-Job-Id": {"$ref": "#/components/headers/XJobIdOptional"},
              "Retry-After": {"$ref": "#/components/headers/RetryAfterOptional"}
            },
            "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/JobProblem"}}}
          }
        }
      }
    }
  },
  "components": {
    "securitySchemes": {
      "bearer": {
        "type": "http",
        "scheme": "bearer",
        "description": "Only when the server is started with an API token: every /v1/ request then needs `Authorization: Bearer <token>`, and answers 401 without it."
      }
    },
    "parameters": {
      "JobId": {
        "name": "id",
        "in": "path",
        "required": true,
        "description": "The job id, as in JobStatus.id.",
        "schema": {"type": "string", "pattern": "^[A-Za-z0-9_-]{1,64}$"}
      },
      "ExampleName": {
        "name": "name",
        "in": "path",
        "required": true,
        "description": "The example's file name, as listed by GET /v1/examples.",
        "schema": {"type": "string", "pattern": "^[A-Za-z0-9_.-]{1,64}$"},
        "example": "practice2.txt"
      },
      "Strict": {
        "name": "strict",
        "in": "query",
        "required": false,
        "description": "Text scenes only. false (lenient, the course's rule): unknown commands and extra trailing arguments are skipped and reported as warnings with their lines. true: they are errors (400). Also accepted: 1 and 0.",
        "schema": {"type": "boolean", "default": false}
      },
      "DepthLimitColor": {
        "name": "depth_limit_color",
        "in": "query",
        "required": false,
        "description": "What a ray past the ray-depth limit returns: the scene's background colour, or black. A rendering option beside the scene, not part of it.",
        "schema": {"type": "string", "enum": ["background", "black"], "default": "background"}
      },
      "Format": {
        "name": "format",
        "in": "query",
        "required": false,
        "description": "The image format of the answer: png (8-bit, tone-mapped), ppm (the same pixels, P6), pfm (linear float RGB, rows bottom to top) or f32 (linear float RGB, raw little-endian, rows top to bottom).",
        "schema": {"type": "string", "enum": ["png", "ppm", "pfm", "f32"], "default": "png"}
      },
      "TimeoutMs": {
        "name": "timeout_ms",
        "in": "query",
        "required": false,
        "description": "How long to wait for the render, in milliseconds; past it the answer is 503 with the job's Location. At most the server's configured maximum (300000 by default; over it is 400); the default wait is configurable too.",
        "schema": {"type": "integer", "minimum": 0, "default": 30000}
      },
      "Threshold": {
        "name": "threshold",
        "in": "query",
        "required": false,
        "description": "A pixel counts in pixels_over when any channel differs by more than this (0..255 units).",
        "schema": {"type": "integer", "minimum": 0, "maximum": 255, "default": 8}
      },
      "Limit": {
        "name": "limit",
        "in": "query",
        "required": false,
        "description": "At most this many jobs.",
        "schema": {"type": "integer", "minimum": 1, "maximum": 1000, "default": 50}
      },
      "StateFilter": {
        "name": "state",
        "in": "query",
        "required": false,
        "description": "Only jobs in this state.",
        "schema": {"$ref": "#/components/schemas/JobState"}
      },
      "IfNoneMatch": {
        "name": "If-None-Match",
        "in": "header",
        "required": false,
        "description": "An ETag from an earlier answer: 304 Not Modified when it still matches.",
        "schema": {"type": "string"}
      },
      "LastEventId": {
        "name": "Last-Event-ID",
        "in": "header",
        "required": false,
        "description": "The id of the last event received: the stream resumes after it (only changes newer than that version are sent).",
        "schema": {"type": "integer", "minimum": 0}
      }
    },
    "headers": {
      "JobLocation": {
        "description": "The job's URL, /v1/jobs/{id}.",
        "required": true,
        "schema": {"type": "string", "examples": ["/v1/jobs/j000001a1b2c3d4e5"]}
      },
      "JobLocationOptional": {
        "description": "The job's URL, /v1/jobs/{id}, when a job was queued.",
        "schema": {"type": "string"}
      },
      "RetryAfterOptional": {
        "description": "Seconds to wait before trying again, when trying again may help.",
        "schema": {"type": "integer", "minimum": 0}
      },
      "WWWAuthenticate": {
        "description": "The auth scheme asked for: Bearer.",
        "required": true,
        "schema": {"type": "string", "examples": ["Bearer realm=\"rt\""]}
      },
      "RetryAfter": {
        "description": "Seconds to wait before trying again.",
        "required": true,
        "schema": {"type": "integer", "minimum": 0}
      },
      "ETag": {
        "description": "A strong entity tag of the image bytes; send it back in If-None-Match.",
        "required": true,
        "schema": {"type": "string", "pattern": "^\"[^\"]*\"$"}
      },
      "Allow": {
        "description": "The methods the path allows, comma separated (HEAD with GET).",
        "required": true,
        "schema": {"type": "string", "examples": ["GET,HEAD,OPTIONS"]}
      },
      "XImageWidth": {
        "description": "Image width in pixels.",
        "schema": {"type": "integer", "minimum": 1}
      },
      "XImageHeight": {
        "description": "Image height in pixels.",
        "schema": {"type": "integer", "minimum": 1}
      },
      "XImageChannels": {
        "description": "Channels per pixel: always 3 (RGB).",
        "schema": {"type": "integer", "const": 3}
      },
      "XJobIdOptional": {
        "description": "The id of the job, when one was queued.",
        "schema": {"type": "string", "pattern": "^[A-Za-z0-9_-]{1,64}$"}
      },
      "XJobId": {
        "description": "The id of the job that rendered the image.",
        "required": true,
        "schema": {"type": "string", "pattern": "^[A-Za-z0-9_-]{1,64}$"}
      }
    },
    "requestBodies": {
      "Scene": {
        "required": true,
        "description": "The scene, in either encoding, chosen by Content-Type (any other Content-Type is 415). Both decode to the same model and render the same bytes.",
        "content": {
          "application/json": {
            "schema": {"$ref": "#/components/schemas/Scene"}
          },
          "text/plain": {
            "schema": {
              "type": "string",
              "description": "The course's line-based format (SCENE.md §3): one command a line (DIMENSIONS w h, BG_COLOR r g b, RAY_DEPTH d, AMBIENT_LIGHT r g b, CAMERA_POSITION/RIGHT/UP/FORWARD x y z, CAMERA_FOV_X a, NEW_PRIMITIVE, PLANE/ELLIPSOID/BOX x y z, POSITION x y z, ROTATION x y z w, COLOR r g b, METALLIC, DIELECTRIC, IOR eta, NEW_LIGHT, LIGHT_INTENSITY/DIRECTION/POSITION/ATTENUATION x y z)."
            },
            "example": "DIMENSIONS 320 240\nCAMERA_POSITION 0 0 0\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\nCAMERA_FOV_X 1.5708\nNEW_PRIMITIVE\nELLIPSOID 1 1 1\nPOSITION 0 0 -3\nCOLOR 1 0 0\n"
          }
        }
      }
    },
    "responses": {
      "BadRequest": {
        "description": "A query parameter is malformed or out of range.",
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "InvalidScene": {
        "description": "The body is not valid JSON or not a valid scene (unknown key or command, wrong arity or type, NaN, non-positive size, zero-length direction, ...), or a query parameter is malformed. The errors name where: a JSON Pointer (path) for JSON scenes, a line for text scenes; warnings list what lenient reading skipped.",
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "Unauthorized": {
        "description": "An API token is configured and the request has no or a wrong `Authorization: Bearer` token.",
        "headers": {"WWW-Authenticate": {"$ref": "#/components/headers/WWWAuthenticate"}},
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "NotFound": {
        "description": "Unknown job or example.",
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "MethodNotAllowed": {
        "description": "The path does not allow the method; Allow lists those it does.",
        "headers": {"Allow": {"$ref": "#/components/headers/Allow"}},
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "NotReady": {
        "description": "The job has not succeeded (queued, running, failed or cancelled): the problem has the job's state.",
        "content": {
          "application/problem+json": {
            "schema": {
              "allOf": [
                {"$ref": "#/components/schemas/Problem"},
                {"type": "object", "required": ["state"]}
              ]
            }
          }
        }
      },
      "Gone": {
        "description": "The job's result was evicted or deleted.",
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "SceneTooLarge": {
        "description": "The body is over the configured size limit, or the scene over a configured limit (width, height, width × height, objects, lights, ray depth); scene limit errors are listed in errors like any scene error.",
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "UnsupportedMediaType": {
        "description": "Content-Type is neither application/json nor text/plain.",
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "QueueFull": {
        "description": "The render queue is full; try again after Retry-After seconds.",
        "headers": {"Retry-After": {"$ref": "#/components/headers/RetryAfter"}},
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "Draining": {
        "description": "The server is shutting down and accepts no new jobs.",
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "StoreUnavailable": {
        "description": "With --redis: the shared job store cannot be reached right now (Redis down or restarting). Retry after the given seconds.",
        "headers": {"Retry-After": {"$ref": "#/components/headers/RetryAfter"}},
        "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
      },
      "NotModified": {
        "description": "The If-None-Match tag matches: the client's copy is current. No body.",
        "headers": {
          "ETag": {"$ref": "#/components/headers/ETag"},
          "X-Image-Width": {"$ref": "#/components/headers/XImageWidth"},
          "X-Image-Height": {"$ref": "#/components/headers/XImageHeight"},
          "X-Image-Channels": {"$ref": "#/components/headers/XImageChannels"}
        }
      }
    },
    "schemas": {
      "Scene": {},
      "JobState": {
        "type": "string",
        "enum": ["queued", "running", "succeeded", "failed", "cancelled"],
        "description": "queued -> running -> succeeded | failed; queued or running -> cancelled."
      },
      "SceneIssue": {
        "type": "object",
        "description": "One scene error or warning: where (line for text scenes, path for JSON scenes) and what.",
        "required": ["message"],
        "additionalProperties": false,
        "properties": {
          "line": {"type": "integer", "minimum": 1, "description": "Text scenes: the 1-based line."},
          "path": {"type": "string", "description": "JSON scenes: the RFC 6901 JSON Pointer of the value (\"\" for the whole document).", "examples": ["/objects/3/radii"]},
          "message": {"type": "string"}
        },
        "oneOf": [{"required": ["line"]}, {"required": ["path"]}]
      },
      "JobError": {
        "type": "object",
        "description": "Why a job failed, as a problem's type, title and detail.",
        "required": ["type", "title", "detail"],
        "properties": {
          "type": {"type": "string"},
          "title": {"type": "string"},
          "detail": {"type": "string"}
        }
      },
      "JobLinks": {
        "type": "object",
        "description": "Where the job and its results are.",
        "required": ["self", "png", "ppm", "pfm", "f32", "events", "compare"],
        "properties": {
          "self": {"type": "string", "examples": ["/v1/jobs/j000001a1b2c3d4e5"]},
          "png": {"type": "string", "examples": ["/v1/jobs/j000001a1b2c3d4e5/image.png"]},
          "ppm": {"type": "string"},
          "pfm": {"type": "string"},
          "f32": {"type": "string"},
          "events": {"type": "string"},
          "compare": {"type": "string"}
        }
      },
      "JobStatus": {
        "type": "object",
        "description": "A job's status. Every member is always present; those not known yet are null.",
        "required": ["id", "state", "progress", "width", "height", "created_at", "started_at", "finished_at",
                     "render_ms", "rays", "integrator", "warnings", "error", "key", "shared", "links"],
        "properties": {
          "id": {"type": "string", "pattern": "^[A-Za-z0-9_-]{1,64}$"},
          "state": {"$ref": "#/components/schemas/JobState"},
          "progress": {"type": "number", "minimum": 0, "maximum": 1, "description": "Share of the image's tiles done."},
          "width": {"type": "integer", "minimum": 1, "description": "Image width in pixels."},
          "height": {"type": "integer", "minimum": 1, "description": "Image height in pixels."},
          "created_at": {"type": "string", "format": "date-time", "description": "RFC 3339 UTC with milliseconds."},
          "started_at": {"type": ["string", "null"], "format": "date-time", "description": "When the render started; null while queued."},
          "finished_at": {"type": ["string", "null"], "format": "date-time", "description": "When the job reached a final state; null before."},
          "render_ms": {"type": ["number", "null"], "minimum": 0, "description": "Render wall time in milliseconds; null until it finishes."},
          "rays": {"type": "integer", "minimum": 0, "description": "Rays traced so far (camera, secondary and shadow rays), updated as tiles finish."},
          "integrator": {"type": "string", "enum": ["whitted", "flat"], "description": "How the scene is shaded: lecture 2's Whitted recursion with ACES and gamma, or lecture 1's flat colours."},
          "warnings": {"type": "array", "items": {"$ref": "#/components/schemas/SceneIssue"}, "description": "What lenient reading of a text scene skipped."},
          "error": {
            "description": "Why the job failed; null otherwise.",
            "oneOf": [{"$ref": "#/components/schemas/JobError"}, {"type": "null"}]
          },
          "key": {"type": "string", "pattern": "^[0-9a-f]{64}$", "description": "SHA-256 of the canonical scene, the rendering options and the renderer version: jobs with the same key render the same bytes."},
          "shared": {"type": "boolean", "description": "The job joined a render another job had started."},
          "links": {"$ref": "#/components/schemas/JobLinks"}
        }
      },
      "JobList": {
        "type": "object",
        "required": ["jobs"],
        "properties": {
          "jobs": {"type": "array", "items": {"$ref": "#/components/schemas/JobStatus"}, "description": "Newest first."}
        }
      },
      "ProgressEvent": {
        "type": "object",
        "description": "The data of a `progress` server-sent event.",
        "required": ["progress"],
        "properties": {
          "progress": {"type": "number", "minimum": 0, "maximum": 1, "description": "Share of the image's tiles done."},
          "state": {"$ref": "#/components/schemas/JobState"},
          "rays": {"type": "integer", "minimum": 0, "description": "Rays traced so far."}
        }
      },
      "GoneEvent": {
        "type": "object",
        "description": "The data of a `done` event for a job deleted or evicted while the stream was open.",
        "required": ["id", "state"],
        "properties": {
          "id": {"type": "string"},
          "state": {"const": "gone"}
        }
      },
      "CompareResult": {
        "type": "object",
        "description": "Per-channel differences of the job's 8-bit image and the reference, in 0..255 units.",
        "required": ["mean_abs_diff", "max_abs_diff", "rmse", "psnr_db", "exact_share", "width", "height", "pixels_over", "diff"],
        "properties": {
          "mean_abs_diff": {"type": "number", "minimum": 0, "description": "Mean absolute difference over all channels."},
          "max_abs_diff": {"type": "integer", "minimum": 0, "maximum": 255, "description": "Largest channel difference."},
          "rmse": {"type": "number", "minimum": 0, "description": "Root mean square difference over all channels."},
          "psnr_db": {"type": ["number", "null"], "description": "Peak signal-to-noise ratio in dB; null when the images are identical."},
          "exact_share": {"type": "number", "minimum": 0, "maximum": 1, "description": "Share of pixels equal in all three channels."},
          "width": {"type": "integer", "minimum": 1},
          "height": {"type": "integer", "minimum": 1},
          "pixels_over": {
            "type": "object",
            "description": "Pixels with a channel differing by more than the threshold.",
            "required": ["threshold", "count", "share"],
            "properties": {
              "threshold": {"type": "integer", "minimum": 0, "maximum": 255},
              "count": {"type": "integer", "minimum": 0},
              "share": {"type": "number", "minimum": 0, "maximum": 1}
            }
          },
          "diff": {"type": "string", "description": "Where the diff image is.", "examples": ["/v1/jobs/j000001a1b2c3d4e5/diff.png"]}
        }
      },
      "Size": {
        "type": "array",
        "description": "[width, height] in pixels.",
        "items": {"type": "integer", "minimum": 0},
        "minItems": 2,
        "maxItems": 2
      },
      "Example": {
        "type": "object",
        "required": ["name", "encoding", "url"],
        "properties": {
          "name": {"type": "string", "examples": ["practice2.txt"]},
          "encoding": {"type": "string", "enum": ["text", "json"]},
          "url": {"type": "string", "examples": ["/v1/examples/practice2.txt"]}
        }
      },
      "ExampleList": {
        "type": "object",
        "required": ["examples"],
        "properties": {
          "examples": {"type": "array", "items": {"$ref": "#/components/schemas/Example"}}
        }
      },
      "Health": {
        "type": "object",
        "required": ["status"],
        "properties": {"status": {"const": "ok"}}
      },
      "Ready": {
        "type": "object",
        "required": ["status"],
        "properties": {
          "status": {"const": "ready"},
          "queue_depth": {"type": "integer", "minimum": 0, "description": "Renders waiting for a worker."},
          "queue_capacity": {"type": "integer", "minimum": 0, "description": "Renders the queue holds before 429."}
        }
      },
      "JobProblem": {
        "description": "A problem about a job of POST /v1/render, with the job's status when there is a job.",
        "allOf": [
          {"$ref": "#/components/schemas/Problem"},
          {"type": "object", "properties": {"job": {"$ref": "#/components/schemas/JobStatus"}}}
        ]
      },
      "Problem": {
        "type": "object",
        "description": "RFC 9457 problem details. type is /problems/<slug>: bad-request, invalid-scene, unauthorized, not-found, method-not-allowed, not-ready, gone, too-large, unsupported-media-type, unprocessable, queue-full, internal, unavailable.",
        "required": ["type", "title", "status", "detail"],
        "properties": {
          "type": {"type": "string", "format": "uri-reference", "pattern": "^/problems/[a-z-]+$", "examples": ["/problems/invalid-scene"]},
          "title": {"type": "string"},
          "status": {"type": "integer", "minimum": 400, "maximum": 599},
          "detail": {"type": "string"},
          "errors": {"type": "array", "items": {"$ref": "#/components/schemas/SceneIssue"}, "description": "Scene errors (400, 413)."},
          "warnings": {"type": "array", "items": {"$ref": "#/components/schemas/SceneIssue"}, "description": "What lenient reading skipped before the errors."},
          "state": {"$ref": "#/components/schemas/JobState", "description": "409: the job's state."}
        }
      }
    }
  }
}
)json";

// $refs of the standalone scene schema point into its own $defs; inside the
// OpenAPI document the same schema sits at components/schemas/Scene.
void rebase_refs(json& j, std::string_view from, const std::string& to) {
  if (j.is_object()) {
    for (auto& [k, v] : j.items()) {
      if (k == "$ref" && v.is_string()) {
        const std::string& ref = v.get_ref<const std::string&>();
        if (ref.starts_with(from)) v = to + ref.substr(from.size());
      } else {
        rebase_refs(v, from, to);
      }
    }
  } else if (j.is_array()) {
    for (auto& v : j) rebase_refs(v, from, to);
  }
}

void append_description(json& schema, const std::string& more) {
  schema["description"] = schema.value("description", std::string()) + " " + more;
}

json build_scene_schema() {
  json s = json::parse(kSceneSchema);
  // The server's limits are configurable (over them is 413, not 400): say the
  // defaults, do not enforce them in the schema.
  const SceneLimits limits;
  auto& p = s["properties"];
  append_description(p["width"], "Server limit (413 over it, configurable): " + std::to_string(limits.max_width) +
                                     " by default, and width × height at most " +
                                     std::to_string(limits.max_pixels) + ".");
  append_description(p["height"], "Server limit (413 over it, configurable): " + std::to_string(limits.max_height) +
                                      " by default, and width × height at most " +
                                      std::to_string(limits.max_pixels) + ".");
  append_description(p["ray_depth"], "Server limit (413 over it, configurable): " +
                                         std::to_string(limits.max_ray_depth) + " by default.");
  append_description(p["samples"], "Server limit (413 over it, configurable): " +
                                       std::to_string(limits.max_samples) + " by default.");
  append_description(p["lights"], "Server limit (413 over it, configurable): " + std::to_string(limits.max_lights) +
                                      " lights by default.");
  append_description(p["objects"], "Server limit (413 over it, configurable): " +
                                       std::to_string(limits.max_objects) + " objects by default.");
  return s;
}

json build_openapi() {
  json doc = json::parse(kOpenApi);
  json scene = scene_json_schema();
  scene.erase("$schema");
  scene.erase("$id");
  rebase_refs(scene, "#/$defs/", "#/components/schemas/Scene/$defs/");
  doc["components"]["schemas"]["Scene"] = std::move(scene);
  doc["info"]["x-renderer-version"] = kRendererVersion;
  // Every route that reads or writes jobs can meet an unreachable job store
  // (api::ServiceUnavailable); where 503 already has a meaning, its
  // description says this one too.
  for (auto& [path, ops] : doc["paths"].items()) {
    const bool jobs = path.rfind("/v1/jobs", 0) == 0 || path == "/v1/render" || path == "/metrics" || path == "/readyz";
    if (!jobs) continue;
    for (auto& [method, op] : ops.items()) {
      if (!op.is_object() || !op.contains("responses")) continue;
      json& responses = op["responses"];
      if (!responses.contains("503")) {
        responses["503"] = {{"$ref", "#/components/responses/StoreUnavailable"}};
      } else if (responses["503"].contains("description")) {
        responses["503"]["description"] =
            responses["503"]["description"].get<std::string>() +
            " With --redis also: the shared job store cannot be reached right now (Retry-After).";
      }
    }
  }
  return doc;
}

}  // namespace

const json& scene_json_schema() {
  static const json schema = build_scene_schema();
  return schema;
}

const json& openapi_document() {
  static const json doc = build_openapi();
  return doc;
}

}  // namespace rt::api
