openapi: 3.1.0
info:
  title: mcmot tracking service
  version: 0.1.0
  summary: Multi-camera multi-object tracking, one synchronized timestep per request.
  description: |
    A client opens a session for a set of calibrated cameras (a configured scene, or inline
    calibrations), then posts one batch of frames per timestep, one image per camera. Each
    answer holds every live track: an id, a cylinder on the ground in metres, a score, and its
    box in every camera. The session keeps its track state between timesteps.

    Units: world lengths are metres; boxes are `[x1, y1, x2, y2]` in pixels of the camera's
    calibrated image, origin top left. Cameras are named by id, never by index.

    Every 4xx and 5xx answer has the body `{"error": {"code", "message", "field"}}`. A request
    that is rejected for any reason leaves its session exactly as it was.

    **Replicas.** With a `state_store` (a Redis that all replicas share), any replica answers
    any session: after every timestep, before its answer, the session's state is written to
    the store, fenced by its version, and a replica that holds no copy, or a stale one, loads
    the newest first. A timestep posted again after it was answered (the same timestep and
    the same images, e.g. a client's retry after the replica that answered it died) gets the
    stored answer, 200. When the store does not answer within `state_store_timeout_ms`, the
    request is 503 `store_unavailable` with `Retry-After`, and nothing changed.
  license:
    name: MIT
servers:
  - url: http://127.0.0.1:8080
paths:
  /v1/sessions:
    post:
      operationId: createSession
      summary: Open a session for a configured scene or for inline cameras.
      description: |
        The client (or a router) may choose the session's id, in the body's `session_id` or
        the `x-mcmot-session-id` header (which must agree if both are sent): 1 to 64
        characters of `[A-Za-z0-9_-]`, not `restore` (422 `invalid_session_id` otherwise).
        Without one, the server makes an unguessable id. Ids are scoped by token: two tokens
        may use one id, and neither learns of the other's session; within one token, an id
        that is open is 409 `session_exists`, on every replica sharing a `state_store`.
      parameters:
        - $ref: '#/components/parameters/SessionIdHeader'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CreateSession'
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '408': { $ref: '#/components/responses/BodyTimeout' }
        '201':
          description: The session is open.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionInfo'
        '400': { $ref: '#/components/responses/BadRequest' }
        '413': { $ref: '#/components/responses/PayloadTooLarge' }
        '415': { $ref: '#/components/responses/UnsupportedMediaType' }
        '409':
          description: This token has a session of that id open (`session_exists`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '422': { $ref: '#/components/responses/Unprocessable' }
        '429': { $ref: '#/components/responses/TooManySessions' }
        '500': { $ref: '#/components/responses/WorkerFailed' }
        '503': { $ref: '#/components/responses/Unavailable' }
    get:
      operationId: listSessions
      summary: Every open session of the token (with a `state_store`, those this replica holds).
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The open sessions, oldest first.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionList'
  /v1/sessions/{id}:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    get:
      operationId: getSession
      summary: A session's cameras and progress.
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The session.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionInfo'
        '404': { $ref: '#/components/responses/NotFound' }
        '503': { $ref: '#/components/responses/Unavailable' }
    delete:
      operationId: deleteSession
      summary: Close a session and drop its state.
      description: |
        The saved state goes first (`state_dir` file or `state_store` entry); if it cannot be
        removed, the session stays open and the answer is 500 `state_not_removed` (or 503
        `store_unavailable`), so a deleted session never comes back after a restart.
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '204':
          description: Closed.
        '404': { $ref: '#/components/responses/NotFound' }
        '500':
          description: The session's saved state could not be removed (`state_not_removed`); it stays open.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '503': { $ref: '#/components/responses/Unavailable' }
  /v1/sessions/{id}/frames:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      operationId: postFrames
      summary: One synchronized timestep; answers the tracks after it.
      description: |
        Multipart form data with one image part (JPEG or PNG) per camera of the session,
        named by camera id, and a `timestep` integer field that must be greater than the
        session's last one. Images must have their calibration's size unless the server's
        `image_size_policy` is `resize`.

        **Missing cameras.** A timestep may leave out any of the session's cameras (one
        that dropped a frame, rebooted or lost its network): the model lifts only the
        cameras present, so the ground features are averaged over the cameras that sent an
        image, never over a black frame. The answer's `cameras_used` lists them; boxes are
        still projected into every camera. A timestep with no camera at all is 422
        `missing_camera`.

        **Timestamps.** `timestamp` (seconds, any origin) is optional. When given, the
        interval since the session's last timestamp sets the tracker's time step: an
        interval of Δ seconds is a prediction of Δ, and counts as Δ / `dt` steps (rounded,
        at least one) for the patience knobs (`inactive_patience`, `reid_patience`,
        `report_coasting`). A longer interval is a longer prediction, not a reset. Once a
        session has sent a timestamp, every later timestep needs one (422 `missing_field`,
        field `timestamp`), greater than the last (409 `timestamp_not_increasing`). Without
        timestamps each timestep is one step of `dt` (the tracker's, 0.5 s by default).
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [timestep]
              properties:
                timestep:
                  type: integer
                  description: Strictly increasing within a session.
                timestamp:
                  type: number
                  description: |
                    Optional capture time in seconds, echoed back. Once sent, required and
                    increasing in every later timestep; sets the tracker's time step.
              additionalProperties:
                # `format: binary` is what generators read as a file part; 3.1 says it with
                # `contentMediaType`, which they ignore.
                type: string
                format: binary
                contentMediaType: image/*
                description: One image file per camera id.
            # The named fields are plain text parts; each camera part is a file whose type
            # the server reads from its bytes, so any image type (or none) will do.
            encoding:
              timestep:
                contentType: text/plain
              timestamp:
                contentType: text/plain
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '408': { $ref: '#/components/responses/BodyTimeout' }
        '200':
          description: The tracks after this timestep.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FrameAnswer'
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '409':
          description: |
            The timestep (`timestep_not_increasing`) or timestamp
            (`timestamp_not_increasing`) is not after the session's last one; nothing
            changed.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '413': { $ref: '#/components/responses/PayloadTooLarge' }
        '415': { $ref: '#/components/responses/UnsupportedMediaType' }
        '422': { $ref: '#/components/responses/Unprocessable' }
        '500': { $ref: '#/components/responses/WorkerFailed' }
        '503': { $ref: '#/components/responses/Unavailable' }
  /v1/sessions/{id}/tracks:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    get:
      operationId: getTracks
      summary: The session's live tracks (active and inactive) as of its last timestep.
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The current track state.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TrackState'
        '404': { $ref: '#/components/responses/NotFound' }
        '503': { $ref: '#/components/responses/Unavailable' }
  /v1/sessions/{id}/events:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    get:
      operationId: streamEvents
      summary: The session live, as Server-Sent Events (what `/viewer` shows).
      description: |
        A `text/event-stream` that stays open: first one `timestep` event with the session's
        state at connecting (`timestep` null before the first), then one per answered
        timestep, each `data` a `TimestepEvent` as one line of JSON; comment lines (`:`)
        keep the connection alive between them. Camera frames ride along only for sessions
        opened with `viewer_frames` on a server that allows them. A client that falls more
        than a few events behind skips to the newest. The stream ends when the session
        closes or the server drains. With auth on it needs the session's bearer token like
        every `/v1` route, so a browser reads it with `fetch()` (EventSource sends no
        headers). At most `max_event_streams_per_session` (8) streams are open on one session
        and `max_event_streams` (32) in all; a stream past either is refused with 429.
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The event stream; each event's `data` is a `TimestepEvent`.
          content:
            text/event-stream:
              schema:
                type: string
        '404': { $ref: '#/components/responses/NotFound' }
        '429':
          description: |
            `too_many_event_streams`: as many streams are open as the cap the message names
            (`max_event_streams_per_session` or `max_event_streams`) allows. Sent with
            `Connection: close`, so a refused viewer holds no connection.
          headers:
            Retry-After:
              description: Seconds to wait before retrying.
              schema: { type: integer }
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Error' }
        '503': { $ref: '#/components/responses/Unavailable' }
  /v1/sessions/{id}/snapshot:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    get:
      operationId: getSnapshot
      summary: The session's whole state, as one opaque snapshot to restore elsewhere.
      description: |
        Everything the session is (its cameras and area, its tracks and the tracker's state,
        its last timestep, its owner) after every timestep answered before this request, as
        one versioned and checksummed binary body, bound to the served model. The bytes are
        those the server keeps in its `state_dir`, if it has one. Pass them unchanged to
        `POST /v1/sessions/restore` on any server of the same model.
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The snapshot.
          content:
            application/octet-stream:
              schema:
                type: string
                contentMediaType: application/octet-stream
        '404': { $ref: '#/components/responses/NotFound' }
        '500': { $ref: '#/components/responses/WorkerFailed' }
        '503': { $ref: '#/components/responses/Unavailable' }
  /v1/sessions/restore:
    post:
      operationId: restoreSession
      summary: Recreate a session from its snapshot, under the same id.
      parameters:
        - $ref: '#/components/parameters/SessionIdHeader'
      description: |
        The body is a snapshot from `GET /v1/sessions/{id}/snapshot` (or a `state_dir` file).
        The session goes on from its last timestep exactly as it would have on the server it
        came from: its next timestep gets the same tracks. With auth on, it belongs to the
        token that restores it. This is how a session moves between servers that share no
        `state_store`. An `x-mcmot-session-id` header, for a router to hash on, must name the
        snapshot's session.
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema:
              type: string
              contentMediaType: application/octet-stream
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '408': { $ref: '#/components/responses/BodyTimeout' }
        '201':
          description: The session is open again, under its own id.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionInfo'
        '409':
          description: A session of that id is open here already (`session_exists`); nothing changed.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '413': { $ref: '#/components/responses/PayloadTooLarge' }
        '415': { $ref: '#/components/responses/UnsupportedMediaType' }
        '422':
          description: |
            The snapshot is refused, with `field` `body` and no session created:
            `snapshot_truncated`, `snapshot_corrupt` (checksum mismatch), `snapshot_forged`
            (with `snapshot_key` set: not signed with this service's key), `snapshot_version`
            (another format version), `snapshot_foreign_model` (taken with another model),
            `snapshot_foreign_tracker` (another `tracker_kind`), `snapshot_invalid` (not a
            snapshot, or a state that does not decode), or a scene over this server's limits or
            that it cannot take (`too_many_cameras`, `image_too_large`, `area_too_large`, ...).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '429': { $ref: '#/components/responses/TooManySessions' }
        '500': { $ref: '#/components/responses/WorkerFailed' }
        '503': { $ref: '#/components/responses/Unavailable' }
  /v1/scenes:
    get:
      operationId: listScenes
      summary: The configured scenes a session may name.
      security:
        - bearerAuth: []
        - {}
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The scenes.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SceneList'
  /healthz:
    get:
      operationId: health
      summary: The process is up and its model worker is running.
      responses:
        '200':
          description: Up.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
        '503': { $ref: '#/components/responses/Unavailable' }
  /readyz:
    get:
      operationId: readiness
      summary: The model is loaded, its worker is running and the server is not draining (503 after SIGTERM).
      responses:
        '200':
          description: Ready.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
        '503': { $ref: '#/components/responses/Unavailable' }
  /metrics:
    get:
      operationId: metrics
      summary: Prometheus metrics in the text exposition format.
      responses:
        '200':
          description: |
            Request latency by route, method and status; model step and decode latency;
            queue depth; active sessions and tracks; rejected requests by reason. Every
            name has the prefix `mcmot_`.
          content:
            text/plain:
              schema:
                type: string
  /openapi.yaml:
    get:
      operationId: openapi
      summary: This document.
      responses:
        '200':
          description: The contract the server answers to.
          content:
            application/yaml:
              schema:
                type: string
  /viewer:
    get:
      operationId: viewer
      summary: A page that shows one session live, picked from the open sessions.
      description: |
        A bird's-eye map of the session's area with every track's cylinder, id and recent
        path, and each camera's latest frame with its boxes and ids, updated from
        `GET /v1/sessions/{id}/events`. Plain HTML, CSS and JS served by this binary
        (`/viewer/viewer.js`, `/viewer/viewer.css`), nothing loaded from elsewhere. The page
        needs no token; the data does, typed into the page (kept in the tab's
        sessionStorage, sent as a header, never in a URL). `/viewer#session=ID` opens a
        session directly.
      responses:
        '200':
          description: The page.
          content:
            text/html:
              schema:
                type: string
components:
  parameters:
    SessionId:
      name: id
      in: path
      required: true
      description: The id `POST /v1/sessions` answered (made by the server, or chosen).
      schema:
        type: string
    SessionIdHeader:
      name: x-mcmot-session-id
      in: header
      required: false
      description: The session's id, before it exists, for the client or a router to choose (and hash on).
      schema:
        type: string
        pattern: '^[A-Za-z0-9_-]{1,64}$'
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: |
        Only when the server has `auth_tokens` (`MCMOT_SERVE_AUTH_TOKENS`): then every `/v1`
        route needs `Authorization: Bearer <token>`, and a session is reachable only with the
        token that opened it (any other gets 404: ids are scoped by token). The other routes
        are always open.
  responses:
    Unauthorized:
      description: |
        No bearer token, or not one this server accepts (`unauthorized`, `field`
        `authorization`). The `WWW-Authenticate` header holds the challenge.
      headers:
        WWW-Authenticate:
          schema:
            type: string
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
    BodyTimeout:
      description: |
        The body did not arrive within `body_read_timeout_s` of the headers (`body_timeout`);
        the connection closes.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
    BadRequest:
      description: The body is not what its content type claims (bad JSON or multipart, empty).
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
    NotFound:
      description: No such session (never opened, deleted or expired), or no such endpoint.
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
    PayloadTooLarge:
      description: The body exceeds the server's `max_body_bytes`.
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
    UnsupportedMediaType:
      description: A wrong request content type, or an image that is neither JPEG nor PNG.
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
    Unprocessable:
      description: |
        Well-formed but not acceptable: a missing, unknown or repeated camera part, a
        non-integer timestep, an undecodable image or one of the wrong size, a non-finite
        or degenerate calibration, an unknown scene. `field` names the culprit.
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
    TooManySessions:
      description: The server's `max_sessions` are open.
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
    WorkerFailed:
      description: The model worker failed on this request (`worker_failed`; the sessions in it were closed), or the session's state could not be saved to `state_dir` (`state_not_saved`; the request was not taken).
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
    Unavailable:
      description: The model queue is full or the decoders are busy (retry after `Retry-After` seconds), the worker is down, the server is draining, the `state_store` did not answer in time (`store_unavailable`), or another replica moved the session on meanwhile (`session_moved`; the retry is answered from the newest state). A request answered 503 changed nothing.
      headers:
        Retry-After:
          description: Seconds to wait before retrying; sent when the queue is full.
          schema:
            type: integer
      content:
        application/json:
          schema: { $ref: '#/components/schemas/Error' }
  schemas:
    Error:
      type: object
      required: [error]
      additionalProperties: false
      properties:
        error:
          type: object
          required: [code, message, field]
          additionalProperties: false
          properties:
            code:
              type: string
              description: Stable and machine-readable, e.g. `timestep_not_increasing`.
              examples: [session_not_found, queue_full, decoders_busy, image_size_mismatch, area_too_large, too_many_cameras, too_many_pixels, area_not_seen, worker_failed, draining, invalid_session_id, session_exists, store_unavailable, session_moved, state_not_removed]
            message:
              type: string
              description: |
                For people. At most 1024 characters and `…(truncated)`: a value the client sent
                is quoted in part at most, so no answer is much larger than its request.
            field:
              type: [string, 'null']
              description: |
                The request field, part, path or header at fault; a name the client sent is
                cut to 200 characters and `…(truncated)`.
    CreateSession:
      type: object
      additionalProperties: false
      description: Either `scene`, or `cameras` with `area`.
      properties:
        session_id:
          type: string
          pattern: '^[A-Za-z0-9_-]{1,64}$'
          description: The id to open the session under; absent, the server makes one.
        scene:
          type: string
          description: A name from `GET /v1/scenes`.
        cameras:
          type: array
          minItems: 1
          items: { $ref: '#/components/schemas/InlineCamera' }
        area: { $ref: '#/components/schemas/Area' }
        left_handed_world:
          type: boolean
          default: false
          description: The calibration's world frame is left-handed (e.g. MultiviewX).
        viewer_frames:
          type: boolean
          default: false
          description: |
            Send each timestep's camera frames, downscaled (at most 480 px a side, JPEG), to
            the session's event stream for `/viewer`. Refused (422 `viewer_frames_disabled`)
            unless the server's `viewer_frames` config allows it.
      oneOf:
        - required: [scene]
        - required: [cameras, area]
    InlineCamera:
      type: object
      additionalProperties: false
      required: [id, width, height, K, distortion, rvec, tvec]
      properties:
        id:
          type: string
          minLength: 1
          description: The camera's id; its image part is named by it.
        width: { type: integer, minimum: 1 }
        height: { type: integer, minimum: 1 }
        K:
          type: array
          description: Intrinsics, row-major 3x3, for the `width` x `height` image.
          minItems: 3
          maxItems: 3
          items:
            type: array
            minItems: 3
            maxItems: 3
            items: { $ref: '#/components/schemas/Real' }
        distortion:
          type: array
          description: OpenCV order k1, k2, p1, p2, k3.
          minItems: 5
          maxItems: 5
          items: { $ref: '#/components/schemas/Real' }
        rvec:
          type: array
          description: Rodrigues vector of the world-to-camera rotation.
          minItems: 3
          maxItems: 3
          items: { $ref: '#/components/schemas/Real' }
        tvec:
          type: array
          description: World-to-camera translation, in `units`.
          minItems: 3
          maxItems: 3
          items: { $ref: '#/components/schemas/Real' }
        units:
          description: |
            The units of `tvec`. A camera that these units put below 0.3 m or above 100 m over
            the ground is refused (422 `invalid_calibration`, field `cameras[i].units`): its
            translation is in other units.
          type: string
          enum: [m, cm, mm]
          default: m
    Real:
      description: |
        A number. JSON has no NaN or infinity; the spellings "NaN", "Infinity" and
        "-Infinity" are read so that such a calibration is rejected (422) naming its field.
      oneOf:
        - type: number
        - type: string
          enum: [NaN, Infinity, -Infinity]
    Area:
      type: object
      description: The ground area people walk in, metres.
      additionalProperties: false
      required: [xmin, xmax, ymin, ymax]
      properties:
        xmin: { type: number }
        xmax: { type: number }
        ymin: { type: number }
        ymax: { type: number }
    CameraInfo:
      type: object
      additionalProperties: false
      required: [id, width, height]
      properties:
        id: { type: string }
        width: { type: integer, minimum: 1 }
        height: { type: integer, minimum: 1 }
    SessionInfo:
      type: object
      additionalProperties: false
      required: [session_id, scene, cameras, created_at, last_timestep, frames_processed, missing_camera_frames, idle_timeout_s, area, viewer_frames, viewers]
      properties:
        session_id:
          type: string
          pattern: '^[0-9a-f]{32}$'
          description: 128 random bits; whoever holds it can use the session.
        scene:
          type: [string, 'null']
          description: The configured scene; null for inline cameras.
        cameras:
          type: array
          items: { $ref: '#/components/schemas/CameraInfo' }
        created_at:
          type: string
          format: date-time
        last_timestep:
          type: [integer, 'null']
          description: The last timestep answered; the next must be greater.
        last_timestamp:
          type: number
          description: The last timestep's `timestamp`; absent until one is sent. The next must be greater.
        frames_processed: { type: integer, minimum: 0 }
        missing_camera_frames:
          type: integer
          minimum: 0
          description: Timesteps answered without an image from at least one of its cameras.
        idle_timeout_s:
          type: integer
          description: The session closes after this long without a request.
        area: { $ref: '#/components/schemas/Area' }
        viewer_frames:
          type: boolean
          description: Its events carry camera frames.
        viewers:
          type: integer
          minimum: 0
          description: Clients streaming its events now.
    SessionList:
      type: object
      additionalProperties: false
      required: [sessions]
      properties:
        sessions:
          type: array
          items: { $ref: '#/components/schemas/SessionInfo' }
    Cylinder:
      type: object
      description: A person standing on the ground, metres.
      additionalProperties: false
      required: [x, y, height, radius]
      properties:
        x: { type: number, description: Foot centre on the ground. }
        y: { type: number }
        height: { type: number }
        radius: { type: number }
    CameraBox:
      type: object
      additionalProperties: false
      required: [camera, bbox, visible]
      properties:
        camera: { type: string }
        bbox:
          description: The projected box clipped to the image; null when the cylinder is behind the camera.
          oneOf:
            - type: 'null'
            - type: array
              minItems: 4
              maxItems: 4
              items: { type: number }
        visible:
          type: boolean
          description: In front of the camera with at least 25% of the box inside the image.
    Track:
      type: object
      additionalProperties: false
      required: [track_id, status, score, cylinder, boxes]
      properties:
        track_id:
          type: integer
          minimum: 1
          description: Never reused within a session.
        status:
          type: string
          enum: [active, inactive, predicted]
          description: >-
            Active tracks were detected this step. Inactive ones were not; they are kept for a
            few steps and may be revived under their id. Predicted ones were not detected either
            but are still reported, at the tracker's prediction (the SORT trackers'
            `report_coasting`).
        score: { type: number, minimum: 0, maximum: 1 }
        cylinder: { $ref: '#/components/schemas/Cylinder' }
        boxes:
          type: array
          description: One per camera of the session, in session order.
          items: { $ref: '#/components/schemas/CameraBox' }
    Timings:
      type: object
      additionalProperties: false
      required: [decode, model, track]
      description: Milliseconds spent decoding images, in the model step, and building tracks.
      properties:
        decode: { type: number, minimum: 0 }
        model: { type: number, minimum: 0 }
        track: { type: number, minimum: 0 }
    FrameAnswer:
      type: object
      additionalProperties: false
      required: [timestep, cameras_used, tracks, timings_ms]
      properties:
        timestep: { type: integer }
        timestamp: { type: number }
        cameras_used:
          type: array
          description: The ids of the cameras this timestep had images of, in session order.
          items: { type: string }
        tracks:
          type: array
          items: { $ref: '#/components/schemas/Track' }
        timings_ms: { $ref: '#/components/schemas/Timings' }
    TrackState:
      type: object
      additionalProperties: false
      required: [session_id, timestep, tracks]
      properties:
        session_id: { type: string }
        timestep: { type: [integer, 'null'] }
        tracks:
          type: array
          items: { $ref: '#/components/schemas/Track' }
    TimestepEvent:
      type: object
      additionalProperties: false
      description: The `data` of a `timestep` event of `GET /v1/sessions/{id}/events`.
      required: [session_id, timestep, tracks, frames]
      properties:
        session_id: { type: string }
        timestep:
          type: [integer, 'null']
          description: Null only in the first event of a session that has answered no timestep.
        timestamp: { type: number }
        cameras_used:
          type: array
          description: The cameras that timestep had images of; empty in a first event.
          items: { type: string }
        tracks:
          type: array
          items: { $ref: '#/components/schemas/Track' }
        frames:
          type: array
          description: One per camera the timestep had, in session order; empty unless the session has `viewer_frames`.
          items: { $ref: '#/components/schemas/CameraFrame' }
    CameraFrame:
      type: object
      additionalProperties: false
      description: A camera's image of the timestep, downscaled; boxes stay in calibration pixels.
      required: [camera, width, height, jpeg_base64]
      properties:
        camera: { type: string }
        width: { type: integer, minimum: 1 }
        height: { type: integer, minimum: 1 }
        jpeg_base64:
          type: string
          contentEncoding: base64
          contentMediaType: image/jpeg
    SceneInfo:
      type: object
      additionalProperties: false
      required: [name, cameras, area]
      properties:
        name: { type: string }
        cameras:
          type: array
          items: { $ref: '#/components/schemas/CameraInfo' }
        area: { $ref: '#/components/schemas/Area' }
    SceneList:
      type: object
      additionalProperties: false
      required: [scenes]
      properties:
        scenes:
          type: array
          items: { $ref: '#/components/schemas/SceneInfo' }
    Health:
      type: object
      additionalProperties: false
      required: [status]
      properties:
        status: { type: string, const: ok }
    Readiness:
      type: object
      additionalProperties: false
      required: [status, model, worker_alive]
      properties:
        status: { type: string, const: ready }
        model: { type: string }
        worker_alive: { type: boolean }
