# Example values: replace them with the bucket's keys (or generate this Secret with your secret manager).
apiVersion: v1
kind: Secret
metadata:
  name: cadforge-secrets
stringData:
  AWS_ACCESS_KEY_ID: change-me-access-key
  AWS_SECRET_ACCESS_KEY: change-me-secret-key
