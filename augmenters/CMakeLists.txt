# Executables of this stage; see README.md here.
