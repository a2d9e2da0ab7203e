# No environment: free-motion experiments.
directives: []
