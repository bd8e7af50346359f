main:
  timeout: 2s
