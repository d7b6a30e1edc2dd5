-- wrk script: POST /v1/plan (quintic) with a slightly different goal on every request
math.randomseed(1)
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
request = function()
  local e1 = (math.random() - 0.5) * 0.2
  local e2 = (math.random() - 0.5) * 0.16
  local e3 = (math.random() - 0.5) * 0.16
  local body = string.format('{"goal": {"euler": [%.5f, %.5f, %.5f]}, "backend": "quintic"}', e1, e2, e3)
  return wrk.format(nil, "/v1/plan", nil, body)
end
