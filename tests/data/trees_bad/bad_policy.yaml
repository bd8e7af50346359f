main:
  parallel: [{shot: action}]
  policy: success_on_any
