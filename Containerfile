# The sailbench image for campaigns on Kubernetes (README.md, "Campaigns on a cluster").
# From the repository's top level:
#   podman build -t sailbench -f Containerfile .      (or: docker build -t sailbench -f Containerfile .)
# then push it where the cluster pulls from and pass it to `sailbench cluster k8s --image`.
# The shard and merge containers run /usr/local/bin/sailbench; a scenario path given
# relative is read from /opt/sailbench, which holds the repository's scenarios/.

FROM rust:1.89-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin sailbench

FROM debian:bookworm-slim
# The report's figures lay their text out with DejaVu Sans.
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends fonts-dejavu-core \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/sailbench /usr/local/bin/sailbench
COPY scenarios /opt/sailbench/scenarios
WORKDIR /opt/sailbench
CMD ["/usr/local/bin/sailbench", "--help"]
