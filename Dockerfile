# Multi-stage build of both binaries: `setpoint` (CLI + service) and `setpoint-sim` (simulator).
#
#   docker build -t setpoint .
#
# The build stage installs the CPU build of PyTorch 2.15.0 into a virtual environment for the
# libtorch that the tch bindings link against; the runtime stage carries only libtorch's shared
# libraries, at the same path, so the binaries' rpath finds them.

FROM rust:1.95-bookworm AS build
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 python3-venv \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
RUN python3 -m venv /src/.venv \
    && /src/.venv/bin/pip install --no-cache-dir --index-url https://download.pytorch.org/whl/cpu torch==2.15.0
COPY . .
ENV LIBTORCH_USE_PYTORCH=1 PATH=/src/.venv/bin:$PATH
RUN cargo build --release --locked --bins \
    && mkdir -p /out \
    && cp target/release/setpoint target/release/setpoint-sim /out/ \
    && TORCH_LIB=$(python -c 'import torch, os; print(os.path.join(os.path.dirname(torch.__file__), "lib"))') \
    && mkdir -p /out/torch-lib && cp -a "$TORCH_LIB"/*.so* /out/torch-lib/ \
    && echo "$TORCH_LIB" > /out/torch-lib-path

FROM debian:bookworm-slim AS runtime
RUN apt-get update \
    && apt-get install -y --no-install-recommends ca-certificates libgomp1 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --create-home --home-dir /var/lib/setpoint setpoint
COPY --from=build /out/torch-lib /opt/torch-lib
COPY --from=build /out/torch-lib-path /opt/torch-lib-path
# Place libtorch where the binaries' rpath expects it.
RUN mkdir -p "$(dirname "$(cat /opt/torch-lib-path)")" && ln -s /opt/torch-lib "$(cat /opt/torch-lib-path)"
COPY --from=build /out/setpoint /out/setpoint-sim /usr/local/bin/
USER setpoint
WORKDIR /var/lib/setpoint
ENTRYPOINT ["setpoint"]
CMD ["--help"]
