# Chaski in a container: the same `make test` / `make demo` a newcomer runs on a fresh machine.
#   docker build -f docker/Dockerfile -t chaski .
#   docker run --rm chaski            # runs the tests
#   docker run --rm chaski make demo  # compiles and simulates the two-arm scenario
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends make && rm -rf /var/lib/apt/lists/*
WORKDIR /chaski
COPY . .
RUN make install PYTHON=python3.11
CMD ["make", "test"]
