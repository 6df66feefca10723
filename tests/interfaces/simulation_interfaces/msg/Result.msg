# The outcome of a call; a service may add its own codes above 100.
uint8 FEATURE_UNSUPPORTED = 0
uint8 OK = 1
uint8 NOT_FOUND = 2
uint8 INCORRECT_STATE = 3
uint8 OPERATION_FAILED = 4

uint8 result
string error_message
