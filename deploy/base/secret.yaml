# Example values: replace them (or generate this Secret with your secret manager) before deploying.
apiVersion: v1
kind: Secret
metadata:
  name: cadforge-secrets
type: Opaque
stringData:
  POSTGRES_USER: cadforge
  POSTGRES_PASSWORD: change-me
  CADFORGE_DATABASE_URL: postgresql+psycopg://cadforge:change-me@cadforge-postgres:5432/cadforge
  CADFORGE_API_KEYS: change-me-api-key
