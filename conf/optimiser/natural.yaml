name: natural
floor: 1.0e-8
