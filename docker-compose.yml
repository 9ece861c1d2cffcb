# The demo against MySQL 8: a controller service (REST API + bridge loop) and the building
# simulator exchange rows through MySQL, the topology the integration tests run with MariaDB.
#
#   docker compose up --build
#   curl -s localhost:8080/health
#
# The trainer runs once and writes a DDPG policy that the controller activates at start-up.

version: "2.4"

x-database-url: &database_url "mysql://setpoint:setpoint@mysql:3306/setpoint"

services:
  mysql:
    image: mysql:8.4
    environment:
      MYSQL_DATABASE: setpoint
      MYSQL_USER: setpoint
      MYSQL_PASSWORD: setpoint
      MYSQL_RANDOM_ROOT_PASSWORD: "yes"
    healthcheck:
      test: ["CMD", "mysqladmin", "ping", "-h", "127.0.0.1", "-usetpoint", "-psetpoint"]
      interval: 2s
      timeout: 2s
      retries: 60
    volumes:
      - mysql-data:/var/lib/mysql

  trainer:
    build: .
    image: setpoint:latest
    command: ["train", "--agent", "ddpg", "--hours", "4000", "--seed", "0", "--out", "/var/lib/setpoint/policies/ddpg"]
    volumes:
      - policies:/var/lib/setpoint/policies

  controller:
    image: setpoint:latest
    command: ["serve", "--listen", "0.0.0.0:8080", "--policy", "/var/lib/setpoint/policies/ddpg"]
    environment:
      SETPOINT_DATABASE_URL: *database_url
      SETPOINT_API_TOKEN: ${SETPOINT_API_TOKEN:-change-me-demo-token-0000}
      SETPOINT_POLICY_DIRS: "[\"/var/lib/setpoint/policies\"]"
    ports:
      - "8080:8080"
    volumes:
      - policies:/var/lib/setpoint/policies
    depends_on:
      mysql:
        condition: service_healthy
      trainer:
        condition: service_completed_successfully

  simulator:
    image: setpoint:latest
    entrypoint: ["setpoint-sim"]
    command: ["run", "--zones", "4", "--hours", "168", "--speed", "1800"]
    environment:
      SETPOINT_DATABASE_URL: *database_url
    depends_on:
      mysql:
        condition: service_healthy
      controller:
        condition: service_started

volumes:
  mysql-data:
  policies:
