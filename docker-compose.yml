# hexatest with Docker Compose (docs/deployment.md).
#
#   docker compose up -d                                   # a lab: PostgreSQL, migration, console
#   docker compose --profile single up -d console-sqlite   # one PC: SQLite only, no PostgreSQL
#
# No secrets in this file: the database password comes from the environment or from a `.env`
# file beside it (POSTGRES_PASSWORD=...). Compose reads the whole file before it picks services,
# so every command needs POSTGRES_PASSWORD set, the single-PC one included.
# Settings are HEXATEST_* variables (server/settings.py); the ones below are what a container needs.
# Variables read here: POSTGRES_PASSWORD (required), POSTGRES_USER, POSTGRES_DB, POSTGRES_HOST and
# POSTGRES_PORT (a console on another PC), STATION, CONSOLE_PORT, VIEW_PORT,
# HEXATEST_DEFAULT_PACING, HEXATEST_ENGINE_RT_PRIORITY.

name: hexatest

# The console's health check (the Dockerfile has the same): /api/health answers 200 once the
# console runs and its database answers.
x-console-healthcheck: &console-healthcheck
  test:
    - CMD
    - python
    - -c
    - "import os, urllib.request as u; u.urlopen('http://127.0.0.1:%s/api/health' % os.environ.get('HEXATEST_PORT', '8000'), timeout=4)"
  interval: 15s
  timeout: 5s
  start_period: 120s
  retries: 3

# Real-time scheduling for the engine process (docs/deployment.md, "Real-time scheduling"): the
# console runs as a non-root user, whose SCHED_FIFO right is the rtprio limit (and its nice -10
# fallback the nice limit); SYS_NICE is the same right for a console run as root.
x-realtime: &realtime
  cap_add: [SYS_NICE]
  ulimits:
    rtprio: 99
    nice: 40

services:
  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: ${POSTGRES_USER:-hexatest}
      POSTGRES_DB: ${POSTGRES_DB:-hexatest}
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      # Over TCP on purpose: while the image initialises a new database its temporary server
      # listens on the Unix socket only, so this passes only once the real server is up.
      test:
        - CMD
        - pg_isready
        - --host=127.0.0.1
        - --username=${POSTGRES_USER:-hexatest}
        - --dbname=${POSTGRES_DB:-hexatest}
      interval: 5s
      timeout: 5s
      start_period: 30s
      retries: 10

  # One-shot: brings the database to the current schema, then exits; the consoles wait for it.
  migrate:
    build: .
    image: hexatest:local
    command: [hexatest, migrate]
    restart: "no"
    environment:
      HEXATEST_DATABASE_URL: &database-url "postgresql+psycopg://${POSTGRES_USER:-hexatest}:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@${POSTGRES_HOST:-postgres}:${POSTGRES_PORT:-5432}/${POSTGRES_DB:-hexatest}"
    depends_on:
      postgres:
        condition: service_healthy

  # The console of one station (its machine, its runs); it lists the runs of every station.
  console:
    <<: *realtime
    build: .
    image: hexatest:local
    command: [hexatest, serve, --host, 0.0.0.0]
    restart: unless-stopped
    # A running test is stopped under control on SIGTERM; give it the time.
    stop_grace_period: 30s
    environment:
      HEXATEST_DATABASE_URL: *database-url
      HEXATEST_STATION: ${STATION:-station-1}
      HEXATEST_MACHINE: sim
      HEXATEST_DATA_DIR: /data
      HEXATEST_HOST: 0.0.0.0
      HEXATEST_PORT: "8000"
      # The page opens the 3-D view on the port the scene reports: publish it unchanged.
      HEXATEST_VISER_HOST: 0.0.0.0
      HEXATEST_VISER_PORT: ${VIEW_PORT:-8080}
      HEXATEST_DEFAULT_PACING: ${HEXATEST_DEFAULT_PACING:-realtime}
      HEXATEST_ENGINE_RT_PRIORITY: ${HEXATEST_ENGINE_RT_PRIORITY:-50}
      HEXATEST_LOG_FORMAT: json
    ports:
      - "${CONSOLE_PORT:-8000}:8000"
      - "${VIEW_PORT:-8080}:${VIEW_PORT:-8080}"
    volumes:
      - console-data:/data
    healthcheck: *console-healthcheck
    depends_on:
      postgres:
        condition: service_healthy
      migrate:
        condition: service_completed_successfully

  # One station on one PC: SQLite in the data volume, migrated by the console at start.
  console-sqlite:
    <<: *realtime
    profiles: [single]
    build: .
    image: hexatest:local
    command: [hexatest, serve, --host, 0.0.0.0]
    restart: unless-stopped
    stop_grace_period: 30s
    environment:
      HEXATEST_STATION: ${STATION:-station-1}
      HEXATEST_MACHINE: sim
      HEXATEST_DATA_DIR: /data
      HEXATEST_HOST: 0.0.0.0
      HEXATEST_PORT: "8000"
      HEXATEST_VISER_HOST: 0.0.0.0
      HEXATEST_VISER_PORT: ${VIEW_PORT:-8080}
      HEXATEST_DEFAULT_PACING: ${HEXATEST_DEFAULT_PACING:-realtime}
      HEXATEST_ENGINE_RT_PRIORITY: ${HEXATEST_ENGINE_RT_PRIORITY:-50}
      HEXATEST_LOG_FORMAT: json
    ports:
      - "${CONSOLE_PORT:-8000}:8000"
      - "${VIEW_PORT:-8080}:${VIEW_PORT:-8080}"
    volumes:
      - sqlite-data:/data
    healthcheck: *console-healthcheck

volumes:
  postgres-data:
  console-data:
  sqlite-data:
