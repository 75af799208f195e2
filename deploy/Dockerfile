# One image for the API, the workers and beat (the command differs).
FROM python:3.11-slim
WORKDIR /app
COPY . /app
RUN pip install --no-cache-dir /app
ENV FIXVISE_INBOX=/inbox
CMD ["fixvise", "worker"]
