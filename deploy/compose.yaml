# Server, PostgreSQL, Zenoh router and a bridge with a simulated Baxter.
#   docker compose -f deploy/compose.yaml up --build
# Put the TLS files (ca.crt, router.crt, router.key) in deploy/tls/ and the credentials in
# deploy/zenoh-credentials.txt (see zenoh/credentials.example) first.
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: quill
      POSTGRES_PASSWORD: quill
      POSTGRES_DB: quill
    volumes: [pgdata:/var/lib/postgresql/data]
  zenoh-router:
    image: eclipse/zenoh:1.10.2
    command: ["-c", "/etc/quill/zenoh-router.json5"]
    volumes:
      - ./zenoh/router.json5:/etc/quill/zenoh-router.json5:ro
      - ./tls:/etc/quill/tls:ro
      - ./zenoh-credentials.txt:/etc/quill/zenoh-credentials.txt:ro
  server:
    build: { context: .., dockerfile: deploy/Dockerfile }
    depends_on: [postgres, zenoh-router]
    environment:
      QUILL_DATABASE: postgres://quill:quill@postgres/quill
    ports: ["8080:8080"]
    volumes:
      - ./quill.toml:/etc/quill/quill.toml:ro
      - ./zenoh/server.json5:/etc/quill/zenoh-server.json5:ro
      - ./tls:/etc/quill/tls:ro
  bridge-baxter-left:
    build: { context: .., dockerfile: deploy/Dockerfile }
    depends_on: [zenoh-router]
    command: ["quill-bridge", "run", "--sim", "--config", "/etc/quill/bridge.toml", "--zenoh", "/etc/quill/zenoh-bridge.json5"]
    volumes:
      - ./bridge-baxter-left.toml:/etc/quill/bridge.toml:ro
      - ./zenoh/bridge-baxter-left.json5:/etc/quill/zenoh-bridge.json5:ro
      - ./tls:/etc/quill/tls:ro
volumes:
  pgdata:
