import: [nowhere.yaml]
main: {shot: action}
