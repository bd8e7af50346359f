main:
  selector: []
