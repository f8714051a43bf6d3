//! Plain HTTP for the tests that look at what a server answers byte by byte (status codes,
//! problem documents, headers): a request and its body read as JSON when it is JSON, and
//! answers read as the API type they must be.

/// POSTs JSON, returning status and body.
pub async fn post(client: &reqwest::Client, url: &str, body: &str) -> (u16, serde_json::Value) {
    let response = client
        .post(url)
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .await
        .expect("request");
    answer(response).await.expect("body")
}

/// GETs, returning status and body.
pub async fn get(client: &reqwest::Client, url: &str) -> (u16, serde_json::Value) {
    let response = client.get(url).send().await.expect("request");
    answer(response).await.expect("body")
}

/// A response's status and its body, parsed as JSON when it is JSON, otherwise kept as a
/// string.
pub async fn answer(
    response: reqwest::Response,
) -> Result<(u16, serde_json::Value), reqwest::Error> {
    let status = response.status().as_u16();
    let text = response.text().await?;
    let body = serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text));
    Ok((status, body))
}

/// A response body read as the API type `T` it must be.
pub fn typed<T: serde::de::DeserializeOwned>(body: &serde_json::Value) -> T {
    serde_json::from_value(body.clone())
        .unwrap_or_else(|e| panic!("not a {} ({e}): {body}", std::any::type_name::<T>()))
}
/// Asserts that a response is an RFC 9457 problem with `status` whose `detail` names `word`.
pub fn assert_problem(response: &(u16, serde_json::Value), status: u16, word: &str) {
    let (got, body) = response;
    assert_eq!(*got, status, "{body}");
    let problem = problem_of(body);
    assert_eq!(problem.status, status, "{body}");
    assert!(
        problem.detail.contains(word),
        "detail should name {word:?}: {body}"
    );
}

/// An error body read as the RFC 9457 problem it must be.
pub fn problem_of(body: &serde_json::Value) -> quill_wire::api::Problem {
    serde_json::from_value(body.clone()).unwrap_or_else(|e| panic!("not a problem ({e}): {body}"))
}
