openapi: 3.0.3
info:
  title: pbgid, the pbgi render daemon
  version: 0.1.0
  description: |
    POST a glTF scene, get an image back. Every further shot of a scene reuses its baked point
    cloud (Step I of point-based global illumination), cached in two levels keyed by the loaded
    scene's content, not the upload's bytes: the surfel geometry and octree shape by a digest of
    the geometry (positions, normals, uvs, triangles, materials without emission, their textures)
    plus the geometry-stage settings, and the lit cloud by that plus a digest of the lighting
    (punctual lights, emission) plus the lighting-stage settings (and the gather-stage ones when
    bounces > 1: the bake's own bounces gather; see Settings' x-stage). Camera, resolution and
    output settings never invalidate either; a scene uploaded again with other lights or emission
    only re-lights the cached geometry (`cache.geometry: hit`).

    Bounded resources: stored scene files under `--scene-store-bytes` (an upload evicts the least
    recently used scenes that no queued or running job needs, else 507); loaded scenes with their
    BVH under `--prepared-bytes`; finished jobs beyond `--job-retention` (a count or an age) are
    deleted with their outputs.

    Limits enforced before any body is read: uploads up to `--max-upload-bytes` (default 256 MiB,
    413 and the connection closed above it), job bodies up to 64 KiB and 64 levels of JSON
    nesting, glTF JSON up to 128 levels, paths up to 256 bytes (414), 64 headers (431), no
    chunked bodies (411), no Content-Encoding (415), a Host that is the listen address (400).
    Ids are checked against their exact format before any lookup: scenes `^[0-9a-f]{64}$`,
    jobs `^[0-9a-f]{32}$`.

    With `--token-file`, every request except `/livez`, `/readyz` and the dashboard's static
    files (`/`, `/dashboard/...`, which hold no data) needs `Authorization: Bearer <token>` (401
    otherwise).

    Every error is `{"error": {"code", "message", "where"}}` with its status; `where` is always
    present: the field at fault, `path` for an unknown route, `body` for invalid JSON, `method`
    for a path served with other methods (405, with `Allow`), else `request` (4xx) or `server`
    (5xx).

    Scenes, outputs and this spec carry an `ETag` (a scene's id; an output's recorded SHA-256;
    the spec's SHA-256); `If-None-Match` with it answers 304 with no body. Outputs honour one
    byte `Range` (206 with `Content-Range`; 416 with `Content-Range: bytes */size` past the
    end; several ranges get the whole file). Other routes ignore `Range`.
servers:
  - url: http://127.0.0.1:8642
security:
  - {}
  - bearer: []
tags:
  - name: scenes
  - name: jobs
  - name: render
  - name: cache
  - name: health
  - name: dashboard

paths:
  /livez:
    get:
      tags: [health]
      summary: The process answers (no token needed).
      operationId: livez
      security: [{}]
      responses:
        "200":
          description: Alive.
          content:
            application/json:
              example: {status: alive}
  /readyz:
    get:
      tags: [health]
      summary: Ready to take work (no token needed); 503 while starting or stopping.
      operationId: readyz
      security: [{}]
      responses:
        "200":
          description: Ready.
          content:
            application/json:
              example: {status: ready}
        "503":
          $ref: "#/components/responses/Unavailable"
  /metrics:
    get:
      tags: [health]
      summary: Prometheus text (jobs by state, render seconds, cache hits/misses/bytes, queue).
      operationId: metrics
      responses:
        "200":
          description: Prometheus exposition format 0.0.4.
          content:
            text/plain:
              example: |
                # HELP pbgid_jobs Jobs by state.
                # TYPE pbgid_jobs gauge
                pbgid_jobs{state="completed"} 12
                pbgid_jobs{state="queued"} 1
                # TYPE pbgid_queue_length gauge
                pbgid_queue_length 1
                # TYPE pbgid_cache_hits_total counter
                pbgid_cache_hits_total 11
                # TYPE pbgid_render_seconds histogram
                pbgid_render_seconds_bucket{le="0.5"} 9
                pbgid_render_seconds_bucket{le="+Inf"} 12
                pbgid_render_seconds_sum 4.2
                pbgid_render_seconds_count 12
  /v1/openapi.yaml:
    get:
      tags: [health]
      summary: This document, as compiled into the daemon.
      operationId: getOpenapi
      responses:
        "200":
          description: The spec (api/openapi.yaml of the daemon's build).
          headers:
            ETag: {description: "The spec's SHA-256, quoted", schema: {type: string}, example: "\"5d41402abc4b2a76b9719d911017c592\""}
          content:
            application/yaml:
              example: "openapi: 3.0.3 ..."
        "304": {$ref: "#/components/responses/NotModified"}
    get:
      tags: [health]
      summary: Daemon, API and cache-format versions.
      operationId: version
      responses:
        "200":
          description: Versions.
          content:
            application/json:
              example: {name: pbgid, version: 0.1.0, api: v1, cache_format: 1, httplib: 0.11.4}

  /v1/scenes:
    post:
      tags: [scenes]
      summary: Upload a scene (GLB, or glTF JSON with data URIs only).
      operationId: uploadScene
      description: |
        The id is the SHA-256 of the body. Uploading the same bytes again answers 200 with the
        same body. The scene is fully validated (every accessor, bufferView and index) before it
        is stored.
      requestBody:
        required: true
        content:
          model/gltf-binary:
            schema: {type: string, format: binary}
            example: "(binary GLB)"
          model/gltf+json:
            schema: {type: string}
            example: '{"asset": {"version": "2.0"}, "buffers": [{"uri": "data:application/octet-stream;base64,..."}]}'
      responses:
        "201":
          description: Stored.
          headers:
            Location: {schema: {type: string}, example: /v1/scenes/9f2c...}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Scene"}
              example:
                id: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6
                format: glb
                bytes: 4588
                triangles: 22
                dropped_degenerate: 0
                lights: 0
                emitters: 2
                cameras: 2
                materials: 4
                bounds: {min: [0, 0, 0], max: [1, 1, 1]}
                warnings: []
        "200":
          description: Already stored; the same body as the first upload.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Scene"}
              example: {id: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6, triangles: 22}
          headers:
            ETag: {description: "The scene id, quoted", schema: {type: string}, example: "\"9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6\""}
        "304": {$ref: "#/components/responses/NotModified"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/InvalidScene"}
        "503": {$ref: "#/components/responses/Unavailable"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
    get:
      tags: [scenes]
      summary: List stored scenes.
      operationId: listScenes
      responses:
        "200":
          description: Scenes, oldest first.
          content:
            application/json:
              schema:
                type: object
                properties:
                  scenes: {type: array, items: {$ref: "#/components/schemas/Scene"}}
              example: {scenes: [{id: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6, triangles: 22}]}
  /v1/scenes/{id}:
    parameters:
      - $ref: "#/components/parameters/SceneId"
    get:
      tags: [scenes]
      summary: A stored scene's summary.
      operationId: getScene
      responses:
        "200":
          description: The upload answer.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Scene"}
              example: {id: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6, triangles: 22}
          headers:
            ETag: {description: "The scene id, quoted", schema: {type: string}, example: "\"9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6\""}
        "304": {$ref: "#/components/responses/NotModified"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
    head:
      tags: [scenes]
      summary: Does the server have this scene? (the client skips the upload when it does)
      operationId: headScene
      responses:
        "200":
          description: Stored (headers only).
          headers:
            Content-Length: {schema: {type: integer}, example: 300}
        "404": {description: Not stored.}
    delete:
      tags: [scenes]
      summary: Delete a scene and the cached point clouds only it used (cache entries are content-addressed; shared ones stay).
      operationId: deleteScene
      responses:
        "204": {description: Deleted.}
        "404": {$ref: "#/components/responses/NotFound"}
        "409":
          description: Queued or running jobs still use the scene.
          content:
            application/json:
              example: {error: {code: conflict, message: "1 queued or running jobs use this scene", where: id}}

  /v1/jobs:
    post:
      tags: [jobs]
      summary: Submit a render job.
      operationId: submitJob
      parameters:
        - name: Idempotency-Key
          in: header
          description: >-
            A replay with the same key and the same request returns the first job (200) instead
            of a new one; the same key with another scene or body is 422 idempotency_mismatch.
          schema: {type: string, maxLength: 128}
          example: shot-0042
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/JobRequest"}
            examples:
              camera_index:
                value:
                  scene: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6
                  camera: 0
                  width: 256
                  height: 256
                  settings: {preset: preview, bounces: 1}
                  outputs: [exr, png]
                  priority: 50
              look_at:
                value:
                  scene: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6
                  camera: {position: [0.5, 0.5, 2.3], look_at: [0.5, 0.4, 0], up: [0, 1, 0], yfov_deg: 40}
                  width: 128
                  height: 128
      responses:
        "202":
          description: Accepted (on disk before this answer).
          headers:
            Location: {schema: {type: string}, example: /v1/jobs/4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
              example: {id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, state: queued, phase: null, progress: 0, attempt: 0}
        "200":
          description: Idempotent replay; the first job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
              example: {id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, state: running}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/LimitExceeded"}
        "429": {$ref: "#/components/responses/QueueFull"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      tags: [jobs]
      summary: List jobs, newest first.
      operationId: listJobs
      parameters:
        - name: state
          in: query
          schema: {type: string, enum: [queued, running, completed, failed, canceled]}
          example: running
        - name: limit
          in: query
          schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
          example: 20
        - name: cursor
          in: query
          description: From a previous page's `next` link (opaque); the page starts after that one's last job.
          schema: {type: string}
          example: "1042"
      responses:
        "200":
          description: Jobs, a page of `limit`; `next` is the link to the following page, null on the last.
          content:
            application/json:
              example: {jobs: [{id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, state: completed}], next: "/v1/jobs?limit=20&cursor=1042"}
        "400": {$ref: "#/components/responses/BadRequest"}
  /v1/jobs/{job_id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: A job's state, phase, progress, cache status and timings.
      operationId: getJob
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
              example:
                id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c
                scene: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6
                state: completed
                phase: null
                progress: 1
                attempt: 1
                priority: 50
                cache: {point_cloud: hit, source: memory}
                phases: [loading, gathering, encoding]
                timings_ms: {queued: 1, load: 0.01, bake: 0, gather: 438, encode: 3.4, total: 442}
                error: null
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
    patch:
      tags: [jobs]
      summary: Change a queued job's priority.
      operationId: patchJob
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [priority]
              additionalProperties: false
              properties:
                priority: {type: integer, minimum: 0, maximum: 100}
            example: {priority: 90}
      responses:
        "200":
          description: The job with its new priority.
          content:
            application/json:
              example: {id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, state: queued, priority: 90}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/jobs/{job_id}/cancel:
    parameters:
      - $ref: "#/components/parameters/JobId"
    post:
      tags: [jobs]
      summary: Cancel a queued job (at once) or a running one (it stops within a tile).
      operationId: cancelJob
      responses:
        "200":
          description: The job, canceled (or still stopping).
          content:
            application/json:
              example: {id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, state: canceled, error: {code: canceled, message: "canceled by request"}}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/jobs/{job_id}/events:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: Server-sent progress events until the job ends.
      operationId: jobEvents
      description: |
        `event: progress` carries {id, state, phase, progress, attempt, cache} whenever one of
        them changes; the last event is named after the final state (`completed`, `failed`,
        `canceled`) and carries the whole job.
      responses:
        "200":
          description: An event stream.
          content:
            text/event-stream:
              example: |
                event: progress
                data: {"id":"4be1...","state":"running","phase":"baking","progress":0.24,"attempt":1,"cache":{"point_cloud":null}}

                event: progress
                data: {"id":"4be1...","state":"running","phase":"gathering","progress":0.52,"attempt":1,"cache":{"point_cloud":"miss","geometry":"hit"}}

                event: completed
                data: {"id":"4be1...","state":"completed", ...}
        "404": {$ref: "#/components/responses/NotFound"}
        "429":
          description: >-
            Too many event streams open, in all (--max-event-streams) or from this client
            address (--max-streams-per-client); each holds a server thread.
          headers:
            Retry-After: {schema: {type: integer}, example: 5}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
              example: {error: {code: too_many_streams, message: "this client has 16 event streams open (--max-streams-per-client)", where: events}}
  /v1/jobs/{job_id}/output.exr:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: The EXR (beauty plus direct, indirect, albedo, normal, depth AOVs).
      operationId: outputExr
      responses:
        "200":
          description: OpenEXR.
          headers:
            ETag: {$ref: "#/components/headers/OutputETag"}
          content:
            image/x-exr:
              example: "(binary EXR)"
        "206": {$ref: "#/components/responses/PartialOutput"}
        "304": {$ref: "#/components/responses/NotModified"}
        "404": {$ref: "#/components/responses/NotFound"}
        "416": {$ref: "#/components/responses/RangeNotSatisfiable"}
        "409": {$ref: "#/components/responses/NotCompleted"}
        "500": {$ref: "#/components/responses/OutputCorrupt"}
  /v1/jobs/{job_id}/output.png:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: The 8-bit sRGB PNG; with aov or exposure, a preview rendered from the job's EXR.
      operationId: outputPng
      description: |
        Without parameters, the job's own PNG. With `aov` and/or `exposure` the daemon renders a
        preview PNG from the job's EXR (so a browser never decodes EXR): radiance layers (beauty,
        direct, indirect, emission) are scaled by 2^exposure and sRGB-encoded exactly as the
        job's PNG (beauty at exposure 0 is the same pixels); albedo as stored; normal as
        (n + 1) / 2; depth as grey, near white, background black. 404 when the job has no EXR
        or the EXR lacks the layer (`/aovs` lists them).
      parameters:
        - name: aov
          in: query
          schema: {type: string, enum: [beauty, direct, indirect, emission, albedo, normal, depth], default: beauty}
          example: indirect
        - name: exposure
          in: query
          schema: {type: number, minimum: -20, maximum: 20, default: 0}
          example: 1.5
      responses:
        "200":
          description: PNG.
          headers:
            ETag: {$ref: "#/components/headers/OutputETag"}
          content:
            image/png:
              example: "(binary PNG)"
        "206": {$ref: "#/components/responses/PartialOutput"}
        "304": {$ref: "#/components/responses/NotModified"}
        "404": {$ref: "#/components/responses/NotFound"}
        "416": {$ref: "#/components/responses/RangeNotSatisfiable"}
        "409": {$ref: "#/components/responses/NotCompleted"}
        "500": {$ref: "#/components/responses/OutputCorrupt"}

  /v1/render:
    post:
      tags: [render]
      summary: One call for curl - the scene in the body, the job in the query, the image back.
      operationId: render
      description: |
        `curl --data-binary @scene.glb -H 'Content-Type: model/gltf-binary'
        'localhost:8642/v1/render?format=png' -o out.png`. Query keys width, height, camera,
        format (png, exr; default png) and priority shape the job; every other key is a render
        setting (`bounces=1&preset=preview&surfel_count=30000`). Waits up to `--sync-timeout`
        seconds, then answers 202 with the job instead.
      parameters:
        - {name: width, in: query, schema: {type: integer, default: 256}, example: 256}
        - {name: height, in: query, schema: {type: integer, default: 256}, example: 256}
        - {name: camera, in: query, schema: {type: integer}, example: 0}
        - {name: format, in: query, schema: {type: string, enum: [png, exr], default: png}, example: png}
        - {name: priority, in: query, schema: {type: integer, minimum: 0, maximum: 100}, example: 50}
        - name: settings
          in: query
          description: Any render setting as its own key (see Settings).
          style: form
          explode: true
          schema: {$ref: "#/components/schemas/Settings"}
          example: {bounces: 1, preset: preview}
      requestBody:
        required: true
        content:
          model/gltf-binary:
            schema: {type: string, format: binary}
            example: "(binary GLB)"
          model/gltf+json:
            schema: {type: string}
            example: '{"asset": {"version": "2.0"}}'
      responses:
        "200":
          description: The image.
          headers:
            X-Pbgi-Scene: {schema: {type: string}, example: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6}
            X-Pbgi-Job: {schema: {type: string}, example: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c}
            X-Pbgi-Cache: {schema: {type: string, enum: [hit, miss, not_needed]}, example: hit}
          content:
            image/png:
              example: "(binary PNG)"
            image/x-exr:
              example: "(binary EXR)"
        "202":
          description: Still rendering after --sync-timeout; poll the job.
          content:
            application/json:
              example: {id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, state: running}
        "400": {$ref: "#/components/responses/BadRequest"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/InvalidScene"}
        "429": {$ref: "#/components/responses/QueueFull"}
        "503": {$ref: "#/components/responses/Unavailable"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}

  /v1/cache:
    get:
      tags: [cache]
      summary: Point-cloud cache figures.
      operationId: getCache
      responses:
        "200":
          description: Counters (hits count memory, disk and shared in-flight bakes).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CacheStats"}
              example: {entries: 2, bytes: 1214000, hits: 5, misses: 2, memory_hits: 4, disk_hits: 1, shared_hits: 0, bakes: 2, evictions: 0, corrupt_files: 0, disk_write_failures: 0, disk_entries: 2, disk_bytes: 1220000, max_bytes: 2147483648, max_disk_bytes: 8589934592}
    delete:
      tags: [cache]
      summary: Empty the cache, in memory and on disk.
      operationId: clearCache
      responses:
        "200":
          description: The figures after clearing.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CacheStats"}
              example: {entries: 0, bytes: 0, disk_entries: 0}

  /v1/jobs/{job_id}/aovs:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [dashboard]
      summary: The layers a completed job's previews can show.
      operationId: jobAovs
      responses:
        "200":
          description: Layers in the job's EXR (only beauty when it asked for PNG alone).
          content:
            application/json:
              example: {id: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, aovs: [beauty, direct, indirect, albedo, normal, depth]}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotCompleted"}
  /v1/events:
    get:
      tags: [dashboard]
      summary: Server-sent changes of every job, one stream for a whole job list.
      operationId: events
      description: |
        First `event: ready` (read the list now: every change after it is sent), then
        `event: job` carrying a job's whole view whenever its state, phase, progress, attempt,
        priority or cache status changes. Watched: the newest 50 jobs and up to 200 queued
        and 200 running ones, checked every 300 ms; a `: keep-alive` comment every 15 s.
      responses:
        "200":
          description: An event stream that stays open.
          content:
            text/event-stream:
              example: |
                event: ready
                data: {}

                event: job
                data: {"id":"4be1...","state":"running","phase":"gathering","progress":0.52, ...}
  /v1/settings:
    get:
      tags: [dashboard]
      summary: Every render setting (key, type, stage, default, range or choices, doc), preset first.
      operationId: listSettings
      responses:
        "200":
          description: The settings table, from which forms are built.
          content:
            application/json:
              example: {settings: [{key: preset, type: enum, stage: null, default: null, choices: [draft, preview, final], doc: "applied first; explicit keys override it"}, {key: bounces, type: int, stage: lighting, default: 1, minimum: 0, maximum: 100, doc: "indirect bounces; 0 = direct only"}]}
  /v1/compare:
    get:
      tags: [dashboard]
      summary: "`pbgi compare`'s figures of job a's image against job b's (the reference)."
      operationId: compareJobs
      description: Reads each job's EXR (its PNG when it has none). Pixel metrics over the beauty RGB values, 8x8 block metrics and fireflies, as in `pbgi compare`.
      parameters:
        - {name: a, in: query, required: true, schema: {type: string, pattern: "^[0-9a-f]{32}$"}, example: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c}
        - {name: b, in: query, required: true, schema: {type: string, pattern: "^[0-9a-f]{32}$"}, example: 9d0e1f2a3b4c5d6e7f8091a2b3c4d5e6}
      responses:
        "200":
          description: The figures.
          content:
            application/json:
              example: {a: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c, b: 9d0e1f2a3b4c5d6e7f8091a2b3c4d5e6, width: 64, height: 64, values: 12288, rmse: 0.021, rel_mse: 0.0043, mean_abs_rel_error: 0.051, max_abs_error: 0.41, max_x: 30, max_y: 9, mean_a: 0.108, mean_b: 0.111, bias: -0.027, nonfinite: 0, fireflies: 0, blocks: {size: 8, count: 64, edge_blocks: 2, worst: 0.12, worst_x: 8, worst_y: 48, p90: 0.06}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotCompleted"}
        "422":
          description: The two images differ in size.
          content:
            application/json:
              example: {error: {code: invalid_request, message: "the images differ in size (64x64 vs 128x128)", where: b}}
  /v1/compare/difference.png:
    get:
      tags: [dashboard]
      summary: The false-colour relative-error image of job a against job b (`pbgi compare --diff`'s map).
      operationId: compareDifference
      parameters:
        - {name: a, in: query, required: true, schema: {type: string}, example: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c}
        - {name: b, in: query, required: true, schema: {type: string}, example: 9d0e1f2a3b4c5d6e7f8091a2b3c4d5e6}
      responses:
        "200":
          description: PNG, |a - b| / (|b| + 0.01) on a log scale from 0.001 (black) to 1 (pale yellow).
          content:
            image/png:
              example: "(binary PNG)"
        "400": {$ref: "#/components/responses/BadRequest"}
        "422": {description: The two images differ in size., content: {application/json: {example: {error: {code: invalid_request, message: the images differ in size, where: b}}}}}
  /:
    get:
      tags: [dashboard]
      summary: The browser dashboard (static files under /dashboard/, served without a token).
      operationId: dashboard
      security: [{}]
      description: |
        HTML, CSS and JavaScript compiled into pbgid; no request leaves the machine. The page
        uses only this API; where pbgid has a token it asks for it once and sends it with every
        request, event streams included (read with fetch, since EventSource cannot send headers).
      responses:
        "200":
          description: The page.
          content:
            text/html:
              example: "<!doctype html>..."
  /dashboard/session:
    get:
      tags: [dashboard]
      summary: Does this daemon want a token, and is the one sent right? (200 either way, no token needed)
      operationId: dashboardSession
      security: [{}]
      responses:
        "200":
          description: The login page's question, answered without a 401.
          content:
            application/json:
              example: {token_required: true, authorized: false}

components:
  securitySchemes:
    bearer: {type: http, scheme: bearer}
  headers:
    OutputETag:
      description: The output's SHA-256 (as recorded in the job's result.outputs), quoted.
      schema: {type: string}
      example: "\"f44e8a7f222839594cddf7690be25e00734ce849fb60faaaa607e21bfe76217e\""
  parameters:
    SceneId:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: "^[0-9a-f]{64}$"}
      example: 9f2c1e7a4b0d3c5e6f8091a2b3c4d5e6f708192a3b4c5d6e7f8091a2b3c4d5e6
    JobId:
      name: job_id
      in: path
      required: true
      schema: {type: string, pattern: "^[0-9a-f]{32}$"}
      example: 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message, where]
          properties:
            code:
              type: string
              description: >-
                invalid_json, invalid_request, invalid_id, invalid_settings, invalid_glb,
                invalid_path, invalid_host, unauthorized, not_found, conflict, not_completed,
                request_timeout, length_required, payload_too_large, uri_too_long,
                unsupported_media_type, invalid_scene, limit_exceeded, idempotency_mismatch,
                queue_full, too_many_streams, headers_too_large, insufficient_storage, not_ready,
                shutting_down, method_not_allowed (405, with Allow), range_not_satisfiable,
                output_corrupt, internal; a failed job's error also: scene_corrupt (upload the
                scene again), job_timeout (--max-job-seconds), canceled, crash_loop
            message: {type: string}
            where: {type: string, description: "glTF path, setting key or request field; path, body, method, request or server"}
      example: {error: {code: invalid_scene, message: "reads 48 bytes past the end of bufferViews[3]", where: "accessors[7]"}}
    Scene:
      type: object
      properties:
        id: {type: string}
        format: {type: string, enum: [glb, gltf]}
        bytes: {type: integer}
        triangles: {type: integer}
        dropped_degenerate: {type: integer}
        lights: {type: integer, description: KHR_lights_punctual lights}
        emitters: {type: integer, description: emissive triangles}
        cameras: {type: integer}
        materials: {type: integer}
        bounds:
          type: object
          nullable: true
          properties:
            min: {type: array, items: {type: number}}
            max: {type: array, items: {type: number}}
        warnings: {type: array, items: {type: string}}
    # Settings: generated by `pbgi settings --openapi` (tests/unit/test_settings.cpp checks it)
    Settings:
      type: object
      description: >-
        Render settings, generated from core's settings table (`pbgi settings --openapi`).
        An unknown key or a bad value is refused (invalid_settings, naming the key). Job
        views show every setting the job renders with. x-stage is the earliest part of a
        render a key changes: geometry and lighting keys are the point-cloud cache's key
        material, gather keys too when bounces > 1, photon keys when cloud_light=photons
        and bounces > 1; camera and output keys never rebake.
      additionalProperties: false
      properties:
        preset:
          type: string
          enum: [draft, preview, final]
          description: "applied first; explicit keys override it"
        surfel_spacing:
          type: number
          minimum: 0
          maximum: 1.0e+30
          default: 0
          x-stage: geometry
          description: "world units between surfels; overrides `surfel_count` when > 0"
        surfel_count:
          type: integer
          minimum: 0
          maximum: 50000000
          default: 0
          x-stage: geometry
          description: "target surfel count (0 = the default, 60000)"
        leaf_size:
          type: integer
          minimum: 1
          maximum: 256
          default: 8
          x-stage: geometry
          description: "surfels per octree leaf"
        group_small_triangles:
          type: boolean
          default: false
          x-stage: geometry
          description: "meshes finer than the spacing: small triangles share surfels so the bake places about `surfel_count`, not one per triangle (see Performance, large mesh)"
        nondiffuse:
          type: string
          enum: [vmf, black]
          default: vmf
          x-stage: geometry
          description: "glossy surfels: diffuse + vMF lobes (NDPBGI), or black occluders (classic PBGI); reported `off` (stats `nondiffuse` 0) when no material is non-diffuse"
        vmf_lobes:
          type: integer
          minimum: 1
          maximum: 8
          default: 3
          x-stage: geometry
          description: "most vMF lobes per glossy surfel and per octree node"
        direct_samples:
          type: integer
          minimum: 1
          maximum: 4096
          default: 16
          x-stage: lighting
          description: "shadow rays per emissive triangle per shading point"
        cluster_sh:
          type: boolean
          default: true
          x-stage: lighting
          description: "SH for curved clusters; false = aggregate disks everywhere (Aqsis)"
        sh_tolerance:
          type: number
          minimum: 0
          maximum: 1.0e+01
          default: 0.05
          x-stage: lighting
          description: "relative radiance spread under which a curved cluster skips the power SH"
        area_lights:
          type: string
          enum: [sampled, surfels]
          default: sampled
          x-stage: lighting
          description: "emitters as shadow-ray lights, or as surfels gathered by Step II"
        bounces:
          type: integer
          minimum: 0
          maximum: 100
          default: 1
          x-stage: lighting
          description: "indirect bounces; 0 = direct only"
        seed:
          type: integer
          minimum: 0
          maximum: 4294967295
          default: 0
          x-stage: lighting
          description: "sample pattern"
        max_solid_angle:
          type: number
          minimum: 1.0e-06
          maximum: 12.566370614359172
          default: 0.03
          x-stage: gather
          description: "the cut: clusters smaller than this (sr, at most 4 pi) are splatted whole"
        microbuffer_res:
          type: integer
          minimum: 1
          maximum: 128
          default: 8
          x-stage: gather
          description: "pixels per cube-face side"
        bounce_spacing:
          type: number
          minimum: 1
          maximum: 64
          default: 6
          x-stage: gather
          description: "surfel bounces (bounces >= 2) gather at receivers this many surfel spacings apart (about 1/spacing^2 of the surfels) and interpolate the rest on the same surface; 1 = at every surfel"
        cloud_light:
          type: string
          enum: [gather, photons]
          default: gather
          x-stage: photon
          description: "where the surfels' bounces (bounces >= 2) come from: surfel-onto-surfel gathers, or a photon map's density estimate (Jensen's global map; direct light stays exact; Russian roulette ends photon paths, so a large `bounces` means until absorbed); every preset sets `photons`"
        photon_count:
          type: integer
          minimum: 1
          maximum: 100000000
          default: 100000
          x-stage: photon
          description: "photons emitted over all emitters (cloud_light=photons)"
        photon_k:
          type: integer
          minimum: 1
          maximum: 4096
          default: 100
          x-stage: photon
          description: "nearest photons per surfel's density estimate (cloud_light=photons)"
        photon_radius:
          type: number
          minimum: 0.01
          maximum: 1.0e+03
          default: 6
          x-stage: photon
          description: "most radius of a surfel's density estimate, in mean surfel spacings (cloud_light=photons)"
        photon_spacing:
          type: number
          minimum: 1
          maximum: 64
          default: 3
          x-stage: photon
          description: "surfels' density estimates at receivers this many surfel spacings apart, interpolated on the same surface; 1 = at every surfel (cloud_light=photons)"
        method:
          type: string
          enum: [pbgi, pathtrace]
          default: pbgi
          x-stage: camera
          description: "PBGI, or the reference path tracer"
        spp:
          type: integer
          minimum: 1
          maximum: 65536
          default: 1
          x-stage: camera
          description: "camera samples per pixel (Owen-scrambled Sobol, box filter; the maximum when adaptive)"
        gather_spacing:
          type: integer
          minimum: 1
          maximum: 16
          default: 2
          x-stage: camera
          description: "coarsest anchor grid of the camera gathers, refined by halves where needed, interpolated on the same surface (1 = a gather at every sample)"
        gather_tolerance:
          type: number
          minimum: 0
          maximum: 1.0e+02
          default: 0.3
          x-stage: camera
          description: "an anchor serves samples within this x the harmonic mean distance its gather saw (smaller: more gathers near corners and contacts)"
        noise_threshold:
          type: number
          minimum: 0
          maximum: 1
          default: 0
          x-stage: camera
          description: "adaptive sampling: a pixel stops at this relative standard error (relMSE scale); spp is then the maximum; 0 = spp everywhere"
        aovs:
          type: boolean
          default: true
          x-stage: output
          description: "EXR carries direct, indirect, emission, albedo, normal and depth layers"
        half_float:
          type: boolean
          default: false
          x-stage: output
          description: "EXR as 16-bit half (saturates at 65504, with a warning)"
      example: {preset: preview, bounces: 1}
    # End of the generated Settings.
    Camera:
      oneOf:
        - type: integer
          description: index into the scene's cameras
        - type: object
          required: [position, look_at]
          additionalProperties: false
          properties:
            position: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
            look_at: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
            up: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
            yfov_deg: {type: number, default: 45}
      example: 0
    JobRequest:
      type: object
      required: [scene]
      additionalProperties: false
      properties:
        scene: {type: string, pattern: "^[0-9a-f]{64}$"}
        camera: {$ref: "#/components/schemas/Camera"}
        width: {type: integer, minimum: 1, maximum: 8192, default: 256}
        height: {type: integer, minimum: 1, maximum: 8192, default: 256}
        settings: {$ref: "#/components/schemas/Settings"}
        outputs: {type: array, items: {type: string, enum: [exr, png]}, default: [exr, png]}
        priority: {type: integer, minimum: 0, maximum: 100, default: 50}
    Job:
      type: object
      properties:
        id: {type: string}
        scene: {type: string}
        state: {type: string, enum: [queued, running, completed, failed, canceled]}
        phase: {type: string, nullable: true, enum: [loading, baking, gathering, encoding]}
        progress:
          type: number
          minimum: 0
          maximum: 1
          description: >-
            never decreases within a run: loading 0.02, baking 0.03-0.5 (surfel placement, then
            direct light, then the surfel bounces), gathering up to 0.95 (from 0.05 when the
            cloud was cached), encoding 0.96, completed 1
        attempt: {type: integer, description: "runs started; a job interrupted by a crash runs again, and fails after 3"}
        priority: {type: integer}
        width: {type: integer}
        height: {type: integer}
        camera: {$ref: "#/components/schemas/Camera"}
        settings: {$ref: "#/components/schemas/Settings"}
        outputs: {type: array, items: {type: string}}
        estimate:
          type: object
          nullable: true
          description: >-
            the cost estimated at submission (docs/daemon.md, Per-job limits), checked against
            --max-job-work and --max-job-memory; work in units of about one ray or one
            microbuffer texel
          properties:
            work: {type: integer}
            bake_work: {type: integer}
            camera_work: {type: integer}
            memory_bytes: {type: integer}
            surfels: {type: integer}
        cache:
          type: object
          properties:
            point_cloud: {type: string, nullable: true, enum: [hit, miss, not_needed]}
            source: {type: string, enum: [memory, disk, shared, baked]}
            key: {type: string, description: "the lit cloud's key (also its cache file's name)"}
            geometry:
              type: string
              enum: [hit, miss, not_needed]
              description: >-
                the geometry level, consulted on a lit-cloud miss: hit = surfel placement and
                octree shape reused, only re-lit; not_needed = the lit cloud was found
            geometry_key: {type: string}
            geometry_source: {type: string, enum: [memory, shared, baked], description: on a lit-cloud miss}
        phases: {type: array, items: {type: string}, description: phases this run went through}
        timings_ms:
          type: object
          properties:
            queued: {type: number}
            load: {type: number}
            bake: {type: number}
            bake_geometry: {type: number, description: "of bake: the geometry stage (0 on a geometry hit)"}
            bake_lighting: {type: number, description: "of bake: the lighting stage"}
            bake_saved: {type: number, description: "the geometry bake time a geometry hit did not repeat"}
            gather: {type: number}
            encode: {type: number}
            total: {type: number}
        stats: {type: object, description: "core's render counts and timings"}
        error:
          nullable: true
          allOf: [{$ref: "#/components/schemas/Error/properties/error"}]
        created_at: {type: string, format: date-time}
        started_at: {type: string, format: date-time, nullable: true}
        finished_at: {type: string, format: date-time, nullable: true}
        links: {type: object}
    CacheStats:
      type: object
      properties:
        entries: {type: integer}
        bytes: {type: integer}
        hits: {type: integer}
        misses: {type: integer}
        memory_hits: {type: integer}
        disk_hits: {type: integer}
        shared_hits: {type: integer}
        bakes: {type: integer}
        evictions: {type: integer}
        corrupt_files: {type: integer}
        disk_write_failures: {type: integer}
        disk_entries: {type: integer}
        disk_bytes: {type: integer}
        max_bytes: {type: integer, description: "--cache-bytes, shared by both levels"}
        max_disk_bytes: {type: integer}
        total_bytes: {type: integer, description: bytes of both levels in memory}
        geometry:
          type: object
          description: The geometry level (memory only, not persisted).
          properties:
            entries: {type: integer}
            bytes: {type: integer}
            hits: {type: integer}
            misses: {type: integer}
            evictions: {type: integer}
            saved_ms: {type: number, description: geometry bake time the hits saved}
            persisted: {type: boolean}
          example: {entries: 1, bytes: 844352, hits: 3, misses: 1, evictions: 0, saved_ms: 64.2, persisted: false}
  responses:
    InsufficientStorage:
      description: The upload does not fit under --scene-store-bytes even after evicting every scene no queued or running job needs.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: insufficient_storage, message: "the scene store holds 15032385536 bytes of scenes that queued or running jobs need; this upload of 2000000000 bytes does not fit under the limit of 17179869184 bytes (--scene-store-bytes)", where: body}}
    BadRequest:
      description: Malformed JSON, an unknown field, a bad setting, a bad id or a broken GLB header.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: invalid_settings, message: "unknown setting (known: ...)", where: bounce}}
    NotModified:
      description: If-None-Match named the current ETag; no body.
    PartialOutput:
      description: The one byte range asked for.
      headers:
        Content-Range: {schema: {type: string}, example: "bytes 0-1023/4572"}
        ETag: {$ref: "#/components/headers/OutputETag"}
      content:
        application/octet-stream:
          example: "(the range's bytes)"
    RangeNotSatisfiable:
      description: The range starts past the end (or is malformed).
      headers:
        Content-Range: {schema: {type: string}, example: "bytes */4572"}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: range_not_satisfiable, message: "the range starts past the output's 4572 bytes", where: Range}}
    MethodNotAllowed:
      description: The path is served, with other methods (listed in Allow).
      headers:
        Allow: {schema: {type: string}, example: "GET, HEAD"}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: method_not_allowed, message: "/livez is served with GET, HEAD, not DELETE", where: method}}
    NotFound:
      description: No such scene, job or route.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: not_found, message: "job 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c not found", where: id}}
    Conflict:
      description: The job is not in a state that allows this.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: conflict, message: "job 4be1... already completed", where: state}}
    NotCompleted:
      description: The job has not completed.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: not_completed, message: "job is running; no output yet", where: state}}
    LengthRequired:
      description: No Content-Length, or a chunked body.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: length_required, message: "chunked bodies are not accepted; send Content-Length", where: Transfer-Encoding}}
    TooLarge:
      description: Body over the cap; answered before the body is read, connection closed.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: payload_too_large, message: "body of 2147483648 bytes is over the cap of 268435456", where: Content-Length}}
    UnsupportedMediaType:
      description: Wrong Content-Type, or a Content-Encoding.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: unsupported_media_type, message: "scenes are model/gltf-binary or model/gltf+json", where: Content-Type}}
    InvalidScene:
      description: The scene is well-formed but invalid (or exceeds a load limit).
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: invalid_scene, message: "reads past the end of bufferViews[0]", where: "accessors[0]"}}
    LimitExceeded:
      description: >-
        The job exceeds a configured limit: width x height x spp (--max-samples), its estimated
        work (--max-job-work) or memory (--max-job-memory), with `where` naming the setting to
        lower; or an Idempotency-Key reused with another request (idempotency_mismatch).
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          examples:
            samples:
              value: {error: {code: limit_exceeded, message: "width x height x spp = 1000000 exceeds the limit of 100000 samples", where: width}}
            work:
              value: {error: {code: limit_exceeded, message: "estimated work of 3.4e+09 units (bake 3.4e+09, camera 3.59e+07) exceeds --max-job-work 1e+10; lower bounces (now 100)", where: bounces}}
            idempotency:
              value: {error: {code: idempotency_mismatch, message: "Idempotency-Key 'shot-0042' was used for job 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c with another scene or request; use a new key for a new job", where: Idempotency-Key}}
    OutputCorrupt:
      description: The output file no longer matches the SHA-256 recorded when it was written.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: output_corrupt, message: "the stored 4be1f0c2a9d84e7f9b1c3d5e7f9a1b3c.png no longer matches the checksum recorded when it was rendered; submit the job again", where: output}}
    QueueFull:
      description: The queue is at --max-queue.
      headers:
        Retry-After: {schema: {type: integer}, example: 5}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: queue_full, message: "the queue holds 1000 jobs (--max-queue)"}}
    Unavailable:
      description: Starting, stopping, or the data folder is below --min-free-disk.
      headers:
        Retry-After: {schema: {type: integer}, example: 60}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: insufficient_storage, message: "the data folder has 12 MiB free, below --min-free-disk"}}
