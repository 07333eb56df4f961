# Scale-out example: three latticeray nodes on one PostgreSQL 16 and one shared data
# directory (a named volume: samples and results, the blobs of every node).
#
#   docker compose up --build
#   curl -s localhost:8081/readyz     # {"status": "ready", "database": "postgresql", …}
#
# Any node answers for every volume and job; a job submitted to one runs on whichever node
# claims it. A node that dies loses its claims after LATTICERAY_LEASE_S and another runs
# its jobs. Set LATTICERAY_TOKEN (the same on every node) before exposing the ports.

x-node: &node
  build: .
  image: latticeray:local
  # The image's own command with the address and the shared directory, spelled out.
  command: ["serve", "--addr", "0.0.0.0:8080", "--data", "/data"]
  environment: &node-environment
    LATTICERAY_DATABASE_URL: postgres://latticeray:latticeray@postgres:5432/latticeray
    LATTICERAY_LEASE_S: "30"
    LATTICERAY_CONCURRENT_JOBS: "2"
    # Per node, besides one listening connection; three nodes stay far below
    # PostgreSQL's default max_connections of 100.
    LATTICERAY_DATABASE_CONNECTIONS: "8"
    LATTICERAY_TOKEN: ${LATTICERAY_TOKEN:-}
  volumes:
    # Docker fills a new named volume from the image's /data, owned by its user 10001.
    - blobs:/data
  depends_on:
    postgres:
      condition: service_healthy
  # The binary checks its own /healthz: the image has no curl.
  healthcheck:
    test: ["CMD", "latticeray", "healthcheck", "--addr", "127.0.0.1:8080"]
    interval: 30s
    timeout: 5s
    start_period: 10s
    retries: 3
  restart: unless-stopped

services:
  postgres:
    image: postgres:16-bookworm
    environment:
      POSTGRES_USER: latticeray
      POSTGRES_PASSWORD: latticeray
      POSTGRES_DB: latticeray
    volumes:
      - database:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U latticeray -d latticeray"]
      interval: 5s
      timeout: 5s
      retries: 12
    restart: unless-stopped

  node1:
    <<: *node
    environment:
      <<: *node-environment
      LATTICERAY_NODE_ID: node1
    ports: ["8081:8080"]

  node2:
    <<: *node
    environment:
      <<: *node-environment
      LATTICERAY_NODE_ID: node2
    ports: ["8082:8080"]

  node3:
    <<: *node
    environment:
      <<: *node-environment
      LATTICERAY_NODE_ID: node3
    ports: ["8083:8080"]

volumes:
  database:
  blobs:
