# expect: :1: a campaign must be a mapping
- straight
- circle
